#pragma once
// Reading one TOML table with "file:line: what is wrong" errors: typed getters with range
// checks, and a warning (with its line) for every key nobody read, i.e. misspelt keys.
// Shared by the daemon's config loader and the fake scenario files.
#include <array>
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

// Reads a whole (config-sized) text file; false if it cannot be opened.
inline bool read_text_file(const std::string& path, std::string& out) {
  std::ifstream in(path);
  if (!in) return false;
  std::stringstream ss;
  ss << in.rdbuf();
  out = ss.str();
  return true;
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
      else if (*v < lo || *v > hi)
        error(n, "'" + name(key) + "' = " + std::to_string(*v) + " is out of range [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
      else out = Real(*v);
    }
  }
  // A fixed-length array of numbers.
  template <std::size_t N>
  bool get_numbers(const std::string& key, std::array<double, N>& out) {
    const toml::node* n = node(key);
    if (!n) return false;
    const toml::array* a = n->as_array();
    if (!a || a->size() != N) {
      error(n, "'" + name(key) + "' must be an array of " + std::to_string(N) + " numbers");
      return false;
    }
    for (std::size_t i = 0; i < N; ++i) {
      const toml::node& e = *a->get(i);
      if (e.is_integer()) out[i] = double(*e.value<std::int64_t>());
      else if (e.is_floating_point()) out[i] = *e.value<double>();
      else {
        error(n, "'" + name(key) + "' must contain only numbers");
        return false;
      }
    }
    return true;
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
