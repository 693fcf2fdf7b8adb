#pragma once
// Reading one TOML table with "file:line: what is wrong" errors: typed getters with range
// checks, and a warning (with its line) for every key nobody read, i.e. misspelt keys.
// Shared by the daemon's config loader and the fake scenario files.
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <optional>
#include <set>
#include <string>
#include <toml++/toml.h>
#include <type_traits>
#include <vector>

namespace uvdar::drivers {

// Config-sized text files are far below this; a path naming /dev/zero or a multi-gigabyte
// file must give an error, not fill the memory.
inline constexpr std::uintmax_t kMaxTextFileBytes = 16u << 20;

// Reads a whole (config-sized) text file; false if it cannot be opened, is not a regular
// file or is larger than kMaxTextFileBytes.
inline bool read_text_file(const std::string& path, std::string& out) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || std::filesystem::file_size(path, ec) > kMaxTextFileBytes || ec)
    return false;
  std::ifstream in(path);
  if (!in) return false;
  std::stringstream ss;
  ss << in.rdbuf();
  out = ss.str();
  return true;
}

// "nan", "inf", "-inf" (TOML spells them so) or the shortest decimal that round-trips.
inline std::string format_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

struct TomlContext {
  std::string source;
  std::vector<std::string>& errors;
  std::vector<std::string>& warnings;

  std::string where(const toml::node* n) const {
    if (n && n->source().begin.line > 0) return source + ":" + std::to_string(n->source().begin.line) + ": ";
    return source + ": ";
  }
};

// Reads the keys of one table, remembering which were read so that unknown (misspelt)
// keys can be warned about with their line.
class TomlSection {
 public:
  TomlSection(const toml::table* table, std::string path, TomlContext& ctx)
      : table_(table), path_(std::move(path)), ctx_(ctx) {}
  ~TomlSection() {
    if (!table_) return;
    for (const auto& [key, node] : *table_)
      if (!seen_.count(std::string(key.str())))
        ctx_.warnings.push_back(ctx_.where(&node) + "unknown key '" + name(std::string(key.str())) +
                                "' ignored (misspelt?)");
  }
  TomlSection(const TomlSection&) = delete;

  std::string name(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const toml::node* node(const std::string& key) {
    seen_.insert(key);
    return table_ ? table_->get(key) : nullptr;
  }
  void error(const toml::node* n, const std::string& msg) { ctx_.errors.push_back(ctx_.where(n) + msg); }
  // A key an older version read: still accepted (a deployed config keeps loading), ignored,
  // and warned about with its line and what replaced it.
  void retired(const std::string& key, const std::string& instead) {
    if (const toml::node* n = node(key))
      ctx_.warnings.push_back(ctx_.where(n) + "'" + name(key) + "' is retired and ignored: " + instead);
  }

  void get(const std::string& key, bool& out) {
    if (const toml::node* n = node(key)) {
      if (auto v = n->value_exact<bool>()) out = *v;
      else error(n, "'" + name(key) + "' must be true or false");
    }
  }
  void get(const std::string& key, std::string& out) {
    if (const toml::node* n = node(key)) {
      if (auto v = n->value_exact<std::string>()) out = *v;
      else error(n, "'" + name(key) + "' must be a string");
    }
  }
  template <typename Int>
    requires std::is_integral_v<Int>
  void get(const std::string& key, Int& out, long long lo, long long hi) {
    if (const toml::node* n = node(key)) {
      auto v = n->value_exact<std::int64_t>();
      if (!v) error(n, "'" + name(key) + "' must be an integer");
      else if (*v < lo || *v > hi)
        error(n, "'" + name(key) + "' = " + std::to_string(*v) + " is out of range [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
      else out = Int(*v);
    }
  }
  template <typename Real>
    requires std::is_floating_point_v<Real>
  void get(const std::string& key, Real& out, double lo, double hi) {
    if (const toml::node* n = node(key)) {
      std::optional<double> v;
      if (n->is_floating_point()) v = n->value<double>();
      else if (n->is_integer()) v = double(*n->value<std::int64_t>());
      if (!v) error(n, "'" + name(key) + "' must be a number");
      else if (const std::string why = range_error(*v, lo, hi); !why.empty()) error(n, "'" + name(key) + "' = " + why);
      else out = Real(*v);
    }
  }
  // A fixed-length array of numbers, each within [lo, hi] (and so finite). On any error
  // `out` is left as it was and false is returned.
  template <std::size_t N>
  bool get_numbers(const std::string& key, std::array<double, N>& out, double lo, double hi) {
    const toml::node* n = node(key);
    if (!n) return false;
    const toml::array* a = n->as_array();
    if (!a || a->size() != N) {
      error(n, "'" + name(key) + "' must be an array of " + std::to_string(N) + " numbers");
      return false;
    }
    std::array<double, N> values{};
    for (std::size_t i = 0; i < N; ++i) {
      const toml::node& e = *a->get(i);
      if (e.is_integer()) values[i] = double(*e.value<std::int64_t>());
      else if (e.is_floating_point()) values[i] = *e.value<double>();
      else {
        error(&e, "'" + name(key) + "' must contain only numbers");
        return false;
      }
      if (const std::string why = range_error(values[i], lo, hi); !why.empty()) {
        error(&e, "'" + name(key) + "[" + std::to_string(i) + "]' = " + why);
        return false;
      }
    }
    out = values;
    return true;
  }
  // Empty if lo <= v <= hi; written so that NaN fails it too (every comparison with NaN
  // is false, so `v < lo || v > hi` would let it through).
  static std::string range_error(double v, double lo, double hi) {
    if (!std::isfinite(v))
      return format_number(v) + " is not a finite number: give a value in [" + format_number(lo) + ", " +
             format_number(hi) + "]";
    if (!(v >= lo && v <= hi))
      return format_number(v) + " is out of range [" + format_number(lo) + ", " + format_number(hi) + "]";
    return {};
  }
  const toml::table* table(const std::string& key) {
    const toml::node* n = node(key);
    if (!n) return nullptr;
    if (!n->is_table()) {
      error(n, "'" + name(key) + "' must be a table ([" + name(key) + "])");
      return nullptr;
    }
    return n->as_table();
  }
  const toml::array* array(const std::string& key) {
    const toml::node* n = node(key);
    if (!n) return nullptr;
    if (!n->is_array()) {
      error(n, "'" + name(key) + "' must be an array");
      return nullptr;
    }
    return n->as_array();
  }
  TomlContext& ctx() { return ctx_; }
  const std::string& path() const { return path_; }
  const toml::table* self() const { return table_; }  // for errors about the table as a whole

 private:
  const toml::table* table_;
  std::string path_;
  TomlContext& ctx_;
  std::set<std::string> seen_;
};


}  // namespace uvdar::drivers
