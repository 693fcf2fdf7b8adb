// Reading and comparing the allocation counter's snapshots (the test's side; this file may
// allocate, the counter may not).
#include <fstream>
#include <sstream>

#include "alloc_counter.hpp"

namespace uvdar::test::alloc {

bool read_snapshot_file(const std::string& path, SnapshotFile& out) {
  std::ifstream in(path);
  if (!in) return false;
  std::string word;
  SnapshotFile f;
  if (!(in >> word) || word != "snapshot" || !(in >> f.seq >> f.mono_ns >> std::ws)) return false;
  std::getline(in, f.mode);
  std::string line;
  while (std::getline(in, line)) {
    if (line == "end") {
      out = std::move(f);
      return true;
    }
    std::istringstream ls(line);
    ThreadCount t;
    int main = 0, alive = 0;
    std::string name;
    if (!(ls >> t.tid >> main >> alive >> t.allocations >> t.bytes)) return false;
    std::getline(ls >> std::ws, name);
    t.main = main != 0;
    t.alive = alive != 0;
    name.copy(t.name, sizeof t.name - 1);
    f.threads.push_back(t);
  }
  return false;  // no "end": written while we read (the writer renames, so this is rare)
}

std::vector<ThreadDelta> difference(const std::vector<ThreadCount>& before, const std::vector<ThreadCount>& after) {
  std::vector<ThreadDelta> out;
  for (const ThreadCount& a : after) {
    // A thread that had already exited when `before` was taken is not part of the window.
    bool was_alive = a.alive;
    for (const ThreadCount& b : before)
      if (b.tid == a.tid) was_alive = b.alive;
    if (!was_alive) continue;
    ThreadDelta d;
    d.tid = a.tid;
    d.name = a.name;
    d.main = a.main;
    d.allocations = a.allocations;
    d.bytes = a.bytes;
    for (const ThreadCount& b : before)
      if (b.tid == a.tid) {
        d.allocations -= b.allocations;
        d.bytes -= b.bytes;
      }
    out.push_back(d);
  }
  return out;
}

std::string describe(const std::vector<ThreadDelta>& deltas) {
  std::string s;
  for (const ThreadDelta& d : deltas)
    s += "  " + d.name + "(" + std::to_string(d.tid) + (d.main ? ", main" : "") + "): " +
         std::to_string(d.allocations) + " allocations, " + std::to_string(d.bytes) + " bytes\n";
  return s;
}

}  // namespace uvdar::test::alloc
