#include "bench/regression_guard.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

namespace uvdar::bench {

const char* const kExpectedHeader =
    "scenario,mode,step,transmitter,distance_m,error_rate,presence_mean,false_ids_per_s,bearing_median_deg,"
    "bearing_p95_deg,first_id_frames,note";

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kNumericColumns = 11;  // every column before the note

using Key = std::tuple<std::string, std::string, int, int>;

std::string fmt(double v, const char* f = "%.4f") {
  if (std::isnan(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string where(const std::string& scenario, const std::string& mode, double distance_m, int tx) {
  char b[160];
  std::snprintf(b, sizeof b, "%s %s at %.1f m (tx %d)", scenario.c_str(), mode.c_str(), distance_m, tx);
  return b;
}

// "-" is NaN; anything else must be a finite number.
bool parse_number(const std::string& s, double& v, bool allow_dash) {
  if (allow_dash && s == "-") {
    v = kNaN;
    return true;
  }
  if (s.empty()) return false;
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(v);
}

bool parse_int(const std::string& s, int& v) {
  double d = 0;
  if (!parse_number(s, d, false) || d != std::floor(d) || d < 0 || d > 1e6) return false;
  v = int(d);
  return true;
}

// One figure that may only rise by `tol` (lower is better). A recorded NaN (none) is
// compared as `nan_recorded_as`, or not at all when that is NaN too; a NaN in the run
// where the recorded row has a figure is a failure of its own, said by `missing`.
void rise_check(std::vector<std::string>& failures, const std::string& at, const char* what, double run, double recorded,
                double tol, double nan_recorded_as, const char* missing) {
  const double rec = std::isnan(recorded) ? nan_recorded_as : recorded;
  if (std::isnan(rec)) return;
  if (std::isnan(run)) {
    if (!std::isnan(recorded)) failures.push_back(at + ": " + missing + " (recorded " + what + " " + fmt(recorded) + ")");
    return;
  }
  if (run > rec + tol)
    failures.push_back(at + ": " + what + " " + fmt(run) + ", recorded " + fmt(recorded) + " (allowed rise " +
                       fmt(tol) + ")");
}

}  // namespace

ExpectedFile parse_expected(std::istream& in, const std::string& source) {
  ExpectedFile out;
  std::set<Key> seen;
  std::string line;
  int n = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty() && line[0] == '#') {
      static const std::string kRecordedBy = "# Recorded by ";
      if (out.recorded_by.empty() && line.rfind(kRecordedBy, 0) == 0) {
        std::string how = line.substr(kRecordedBy.size());
        how = how.substr(0, how.find(". "));
        if (!how.empty() && how.back() == '.') how.pop_back();
        out.recorded_by = how;
      }
      continue;
    }
    if (line.empty()) continue;
    const std::string at = source + ":" + std::to_string(n) + ": ";
    if (!header) {
      if (line != kExpectedHeader) {
        out.errors.push_back(at + "the header is not \"" + std::string(kExpectedHeader) +
                             "\": re-record with uvdar-bench --short --write-expected FILE");
        return out;
      }
      header = true;
      continue;
    }
    std::vector<std::string> f;
    std::size_t pos = 0;
    for (int i = 0; i < kNumericColumns; ++i) {
      const std::size_t comma = line.find(',', pos);
      if (comma == std::string::npos) break;
      f.push_back(line.substr(pos, comma - pos));
      pos = comma + 1;
    }
    if (f.size() != std::size_t(kNumericColumns)) {
      out.errors.push_back(at + "expected " + std::to_string(kNumericColumns + 1) + " columns (" + kExpectedHeader + ")");
      continue;
    }
    ExpectedRow r;
    r.scenario = f[0];
    r.mode = f[1];
    r.note = line.substr(pos);
    r.line = n;
    const bool ok = !r.scenario.empty() && !r.mode.empty() && parse_int(f[2], r.step) && parse_int(f[3], r.transmitter) &&
                    parse_number(f[4], r.distance_m, false) && parse_number(f[5], r.error_rate, true) &&
                    parse_number(f[6], r.presence_mean, true) && parse_number(f[7], r.false_ids_per_s, false) &&
                    parse_number(f[8], r.bearing_median_deg, true) && parse_number(f[9], r.bearing_p95_deg, true) &&
                    parse_number(f[10], r.first_id_frames, true);
    if (!ok) {
      out.errors.push_back(at + "malformed row: scenario and mode, step and transmitter (whole numbers), then finite "
                                "numbers or \"-\" (none) for the figures");
      continue;
    }
    if (!seen.insert({r.scenario, r.mode, r.step, r.transmitter}).second) {
      out.errors.push_back(at + "row " + where(r.scenario, r.mode, r.distance_m, r.transmitter) + " is recorded twice");
      continue;
    }
    out.rows.push_back(std::move(r));
  }
  if (!header) out.errors.push_back(source + ": no header line \"" + std::string(kExpectedHeader) + "\"");
  else if (out.rows.empty() && out.errors.empty()) out.errors.push_back(source + ": no recorded rows");
  return out;
}

ExpectedFile read_expected(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    ExpectedFile out;
    out.errors.push_back(path + ": cannot open the recorded figures (record them with uvdar-bench --short "
                                "--write-expected " + path + ")");
    return out;
  }
  return parse_expected(in, path);
}

void write_expected(std::ostream& o, const std::vector<ScoreRow>& rows, const std::vector<ExpectedRow>& previous,
                    const std::string& how_recorded) {
  std::map<Key, std::string> notes;
  for (const ExpectedRow& p : previous) notes[{p.scenario, p.mode, p.step, p.transmitter}] = p.note;
  o << "# Recorded by " << how_recorded << ".\n"
    << "# The regression guard (bench/regression_guard.hpp) compares the worst over the variants\n"
    << "# with these figures: it fails a run that lacks a row, decodes nothing where a row decoded something, or is worse\n"
    << "# than a row beyond the tolerances. \"-\" = none (nothing decoded, no right ID). A row whose\n"
    << "# presence is at most the presence tolerance (0.05) cannot fail on presence: its note says\n"
    << "# why it is kept (the guard fails it without one). Notes are kept when re-recording.\n"
    << kExpectedHeader << '\n';
  for (const ScoreRow& r : rows) {
    const auto it = notes.find({r.scenario, r.mode, r.step, r.transmitter});
    o << r.scenario << ',' << r.mode << ',' << r.step << ',' << r.transmitter << ',' << r.distance_m << ','
      << fmt(r.error_rate) << ',' << fmt(r.presence_mean) << ',' << fmt(r.false_ids_per_s) << ','
      << fmt(r.bearing_median_deg) << ',' << fmt(r.bearing_p95_deg) << ',' << fmt(r.first_id_frames, "%.2f") << ','
      << (it == notes.end() ? std::string() : it->second) << '\n';
  }
}

GuardResult check_against_expected(const std::vector<ScoreRow>& run, const std::vector<ExpectedRow>& expected,
                                   const GuardTolerances& tol) {
  GuardResult g;
  std::map<Key, const ScoreRow*> by_key;
  for (const ScoreRow& r : run) by_key[{r.scenario, r.mode, r.step, r.transmitter}] = &r;
  std::set<Key> recorded;
  for (const ExpectedRow& e : expected) {
    const Key key{e.scenario, e.mode, e.step, e.transmitter};
    recorded.insert(key);
    const std::string at = where(e.scenario, e.mode, e.distance_m, e.transmitter);
    if ((std::isnan(e.presence_mean) || e.presence_mean <= tol.presence) &&
        e.note.find_first_not_of(" \t") == std::string::npos)
      g.failures.push_back(at + ": recorded presence " + fmt(e.presence_mean) +
                           " is at most the presence tolerance, so the row cannot fail on presence, and it has no note saying why it is kept (line " +
                           std::to_string(e.line) + "): write one, or drop the row");
    const auto it = by_key.find(key);
    if (it == by_key.end()) {
      g.failures.push_back(at + ": recorded, but missing from this run (run every mode and scenario, or re-record)");
      continue;
    }
    ++g.compared;
    const ScoreRow& r = *it->second;
    rise_check(g.failures, at, "error rate", r.error_rate, e.error_rate, tol.error_rate, 0.0,
               "nothing decoded, no error rate");
    const double pr = std::isnan(r.presence_mean) ? 0 : r.presence_mean;
    const double epr = std::isnan(e.presence_mean) ? 0 : e.presence_mean;
    if (pr < epr - tol.presence)
      g.failures.push_back(at + ": presence " + fmt(pr) + ", recorded " + fmt(epr) + " (allowed fall " +
                           fmt(tol.presence) + ")");
    rise_check(g.failures, at, "false IDs/s", r.false_ids_per_s, e.false_ids_per_s, tol.false_ids_per_s, kNaN, "");
    rise_check(g.failures, at, "bearing error median deg", r.bearing_median_deg, e.bearing_median_deg,
               tol.bearing_median_deg, kNaN, "no right ID, no bearing error");
    rise_check(g.failures, at, "bearing error p95 deg", r.bearing_p95_deg, e.bearing_p95_deg, tol.bearing_p95_deg,
               kNaN, "no right ID, no bearing error");
    rise_check(g.failures, at, "frames to first ID", r.first_id_frames, e.first_id_frames, tol.first_id_frames, kNaN,
               "no signal decoded, no time to first ID");
  }
  for (const ScoreRow& r : run)
    if (!recorded.count({r.scenario, r.mode, r.step, r.transmitter}))
      g.failures.push_back(where(r.scenario, r.mode, r.distance_m, r.transmitter) +
                           ": not recorded, so not guarded (record it with --write-expected)");
  return g;
}

}  // namespace uvdar::bench
