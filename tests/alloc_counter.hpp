#pragma once
// Counts every heap allocation per thread: malloc, calloc, realloc, reallocarray,
// aligned_alloc, posix_memalign, memalign, valloc, pvalloc and every operator new variant
// (plain, array, nothrow, align_val_t), whoever calls them (our code, libstdc++, Eigen,
// GLib, Asio, glibc's own fopen or printf).
//
// Two ways to use tests/alloc_counter.cpp:
// - linked into a test binary: its definitions of those functions are strong symbols of the
//   executable, so every library in the process calls them; snapshot() reads the counts;
// - as libuvdar_alloc_counter.so under LD_PRELOAD, for the real daemon: with
//   UVDAR_ALLOC_COUNTER_OUT=<file> in the environment a thread of its own ("alloc-counter")
//   rewrites <file> every UVDAR_ALLOC_COUNTER_PERIOD_MS (default 100) with one line per
//   thread (see read_snapshot_file).
// Every allocation is forwarded to glibc's own allocator (__libc_malloc and friends).
//
// Under a sanitizer (ASan, TSan) the allocator is the sanitizer's and must not be replaced:
// the counter then installs a sanitizer malloc hook instead, which sees the same calls.
// mode() says which one is counting.
#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace uvdar::test::alloc {

struct ThreadCount {
  pid_t tid = 0;
  char name[16] = {};            // the thread's pthread name (/proc/self/task/<tid>/comm)
  bool main = false;             // the process's main thread (tid == pid)
  bool alive = true;             // false: the thread has exited; name is the last one read
  std::uint64_t allocations = 0;  // heap allocations made on this thread since it started
  std::uint64_t bytes = 0;        // bytes they asked for
};

}  // namespace uvdar::test::alloc

extern "C" {
// Fills `out` with every live thread of the process (with 0 if it never allocated) and
// every exited thread that allocated; returns how many there are (may exceed `max`).
// Makes no allocation itself.
std::size_t uvdar_alloc_counter_snapshot(uvdar::test::alloc::ThreadCount* out, std::size_t max);
// "glibc interposition" or "sanitizer malloc hook".
const char* uvdar_alloc_counter_mode();
}

namespace uvdar::test::alloc {

inline std::vector<ThreadCount> snapshot() {
  std::vector<ThreadCount> v(256);
  v.resize(std::min(v.size(), uvdar_alloc_counter_snapshot(v.data(), v.size())));
  return v;
}

inline std::string mode() { return uvdar_alloc_counter_mode(); }

// What one snapshot file (written under LD_PRELOAD) holds: a header line
// "snapshot <seq> <CLOCK_MONOTONIC ns> <mode>", then "<tid> <main 0/1> <alive 0/1>
// <allocations> <bytes> <name>" per thread, then "end". Returns false while the file is
// missing or half written.
struct SnapshotFile {
  std::uint64_t seq = 0;
  std::int64_t mono_ns = 0;
  std::string mode;
  std::vector<ThreadCount> threads;
};
bool read_snapshot_file(const std::string& path, SnapshotFile& out);

// Allocations per thread between two snapshots, keyed by tid; threads only in `after`
// count from 0; threads that had exited before `before` are left out.
struct ThreadDelta {
  pid_t tid = 0;
  std::string name;
  bool main = false;
  std::uint64_t allocations = 0;
  std::uint64_t bytes = 0;
};
std::vector<ThreadDelta> difference(const std::vector<ThreadCount>& before, const std::vector<ThreadCount>& after);
// "name(tid): n allocations, b bytes" per thread, for failure messages and the log.
std::string describe(const std::vector<ThreadDelta>& deltas);

}  // namespace uvdar::test::alloc
