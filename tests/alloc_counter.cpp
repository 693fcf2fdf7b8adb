// The allocation counter (see alloc_counter.hpp). Nothing here may allocate: it runs inside
// malloc. Threads get a slot of a fixed table on their first allocation; a slot is written
// by its own thread only (relaxed atomics, no lock), and read by snapshot().
#include "alloc_counter.hpp"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define UVDAR_ALLOC_COUNTER_HOOKS 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define UVDAR_ALLOC_COUNTER_HOOKS 1
#endif
#endif

#ifdef UVDAR_ALLOC_COUNTER_HOOKS
// From the sanitizer runtime (libasan, libtsan); GCC ships no allocator_interface.h.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
#endif

using uvdar::test::alloc::ThreadCount;

namespace {

constexpr int kSlots = 1024;  // threads that ever allocated; the last slot takes any excess

struct Slot {
  std::atomic<pid_t> tid{0};
  std::atomic<std::uint64_t> allocations{0};
  std::atomic<std::uint64_t> bytes{0};
  char name[16] = {};  // last name snapshot() read, kept for threads that exit
};

Slot g_slots[kSlots];
std::atomic<int> g_used{0};
// -1: this thread has no slot yet. initial-exec: no allocation on first access, also
// when this is a preloaded shared library.
__thread int t_slot __attribute__((tls_model("initial-exec"))) = -1;

pid_t current_tid() { return pid_t(::syscall(SYS_gettid)); }

void count(std::size_t bytes) {
  int s = t_slot;
  if (s < 0) {
    s = g_used.fetch_add(1, std::memory_order_relaxed);
    if (s >= kSlots) s = kSlots - 1;
    g_slots[s].tid.store(current_tid(), std::memory_order_release);
    t_slot = s;
  }
  Slot& slot = g_slots[s];
  slot.allocations.store(slot.allocations.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  slot.bytes.store(slot.bytes.load(std::memory_order_relaxed) + bytes, std::memory_order_relaxed);
}

bool thread_alive(pid_t tid) {
  char path[64];
  std::snprintf(path, sizeof path, "/proc/self/task/%d", int(tid));
  return ::access(path, F_OK) == 0;
}

void read_name(pid_t tid, char (&name)[16]) {
  char path[64];
  std::snprintf(path, sizeof path, "/proc/self/task/%d/comm", int(tid));
  const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;
  char buf[32];
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) return;
  std::size_t len = std::size_t(n);
  if (buf[len - 1] == '\n') --len;
  if (len > 15) len = 15;
  std::memcpy(name, buf, len);
  name[len] = 0;
}

// The process's threads, from /proc/self/task, read with getdents64 (opendir allocates).
std::size_t live_threads(pid_t* out, std::size_t max) {
  const int fd = ::open("/proc/self/task", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return 0;
  std::size_t n = 0;
  alignas(8) char buf[4096];
  for (;;) {
    const long got = ::syscall(SYS_getdents64, fd, buf, sizeof buf);
    if (got <= 0) break;
    for (long off = 0; off < got;) {
      struct Dirent {
        std::uint64_t ino;
        std::int64_t off;
        unsigned short reclen;
        unsigned char type;
        char name[1];
      };
      const auto* d = reinterpret_cast<const Dirent*>(buf + off);
      if (d->name[0] >= '0' && d->name[0] <= '9' && n < max) out[n++] = pid_t(std::atoi(d->name));
      off += d->reclen;
    }
  }
  ::close(fd);
  return n;
}

}  // namespace

extern "C" std::size_t uvdar_alloc_counter_snapshot(ThreadCount* out, std::size_t max) {
  const pid_t pid = ::getpid();
  std::size_t n = 0;
  auto put = [&](pid_t tid, std::uint64_t allocations, std::uint64_t bytes, const char* name, bool alive) {
    if (n < max) {
      ThreadCount& t = out[n];
      t = ThreadCount{};
      t.tid = tid;
      t.main = tid == pid;
      t.alive = alive;
      t.allocations = allocations;
      t.bytes = bytes;
      std::memcpy(t.name, name, sizeof t.name);
      t.name[sizeof t.name - 1] = 0;
    }
    ++n;
  };
  const int used = std::min(g_used.load(std::memory_order_acquire), kSlots);
  for (int i = 0; i < used; ++i) {
    Slot& s = g_slots[i];
    const pid_t tid = s.tid.load(std::memory_order_acquire);
    if (tid == 0) continue;  // claimed a moment ago, not stamped yet
    const bool alive = thread_alive(tid);
    if (alive) read_name(tid, s.name);
    put(tid, s.allocations.load(std::memory_order_relaxed), s.bytes.load(std::memory_order_relaxed), s.name, alive);
  }
  // Threads that never allocated: listed with 0, so that a caller can tell "no
  // allocation" from "no such thread".
  pid_t tids[512];
  const std::size_t live = live_threads(tids, 512);
  for (std::size_t k = 0; k < live; ++k) {
    bool known = false;
    for (int i = 0; i < used && !known; ++i) known = g_slots[i].tid.load(std::memory_order_relaxed) == tids[k];
    if (known) continue;
    char name[16] = {};
    read_name(tids[k], name);
    put(tids[k], 0, 0, name, true);
  }
  return n;
}

#ifdef UVDAR_ALLOC_COUNTER_HOOKS

// The sanitizer's allocator serves malloc and new alike and calls this on every allocation.
namespace {
void on_sanitizer_malloc(const volatile void*, std::size_t size) { count(size); }
void on_sanitizer_free(const volatile void*) {}  // the runtime refuses a null free hook
__attribute__((constructor)) void install_hook() {
  if (__sanitizer_install_malloc_and_free_hooks(on_sanitizer_malloc, on_sanitizer_free) == 0) {
    static const char msg[] = "alloc_counter: the sanitizer refused the malloc hook; nothing is counted\n";
    (void)!::write(2, msg, sizeof msg - 1);
    std::abort();  // a counter that counts nothing would pass every test
  }
}
}  // namespace
extern "C" const char* uvdar_alloc_counter_mode() { return "sanitizer malloc hook"; }

#else

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* __libc_valloc(std::size_t);
void* __libc_pvalloc(std::size_t);
void __libc_free(void*);

const char* uvdar_alloc_counter_mode() { return "glibc interposition"; }

void* malloc(std::size_t n) {
  count(n);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  count(n * size);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  count(n);
  return __libc_realloc(p, n);
}
void* reallocarray(void* p, std::size_t n, std::size_t size) {
  std::size_t total = 0;
  if (__builtin_mul_overflow(n, size, &total)) {
    errno = ENOMEM;
    return nullptr;
  }
  count(total);
  return __libc_realloc(p, total);
}
void free(void* p) { __libc_free(p); }
void* memalign(std::size_t align, std::size_t n) {
  count(n);
  return __libc_memalign(align, n);
}
void* aligned_alloc(std::size_t align, std::size_t n) {
  count(n);
  return __libc_memalign(align, n);
}
int posix_memalign(void** out, std::size_t align, std::size_t n) {
  if (align < sizeof(void*) || (align & (align - 1)) != 0) return EINVAL;
  count(n);
  void* p = __libc_memalign(align, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
void* valloc(std::size_t n) {
  count(n);
  return __libc_valloc(n);
}
void* pvalloc(std::size_t n) {
  count(n);
  return __libc_pvalloc(n);
}
}  // extern "C"

// Every operator new, counted once (not again in the malloc they would call).
namespace {
void* counted_new(std::size_t n) {
  count(n);
  for (;;) {
    if (void* p = __libc_malloc(n ? n : 1)) return p;
    std::new_handler h = std::get_new_handler();
    if (!h) throw std::bad_alloc();
    h();
  }
}
void* counted_new_aligned(std::size_t n, std::align_val_t a) {
  count(n);
  const std::size_t align = std::max(std::size_t(a), sizeof(void*));
  for (;;) {
    if (void* p = __libc_memalign(align, n ? n : 1)) return p;
    std::new_handler h = std::get_new_handler();
    if (!h) throw std::bad_alloc();
    h();
  }
}
}  // namespace

void* operator new(std::size_t n) { return counted_new(n); }
void* operator new[](std::size_t n) { return counted_new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return counted_new(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void* operator new(std::size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return counted_new_aligned(n, a);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t& t) noexcept { return operator new(n, a, t); }
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { __libc_free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { __libc_free(p); }

#endif

// Under LD_PRELOAD: the reporter thread. It only exists when UVDAR_ALLOC_COUNTER_OUT is
// set, so a test binary that links the counter in gets no extra thread.
#ifdef UVDAR_ALLOC_COUNTER_REPORTER
namespace {

const char* g_out_path = nullptr;
long g_period_ms = 100;

void write_snapshot(std::uint64_t seq) {
  static ThreadCount threads[1024];
  const std::size_t n = std::min<std::size_t>(uvdar_alloc_counter_snapshot(threads, 1024), 1024);
  char tmp[4096];
  std::snprintf(tmp, sizeof tmp, "%s.tmp", g_out_path);
  const int fd = ::open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return;
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  char line[256];
  int len = std::snprintf(line, sizeof line, "snapshot %llu %lld %s\n", (unsigned long long)seq,
                          (long long)now.tv_sec * 1000000000LL + now.tv_nsec, uvdar_alloc_counter_mode());
  bool ok = ::write(fd, line, std::size_t(len)) == len;
  for (std::size_t i = 0; i < n && ok; ++i) {
    const ThreadCount& t = threads[i];
    len = std::snprintf(line, sizeof line, "%d %d %d %llu %llu %s\n", int(t.tid), int(t.main), int(t.alive),
                        (unsigned long long)t.allocations, (unsigned long long)t.bytes, t.name);
    ok = ::write(fd, line, std::size_t(len)) == len;
  }
  ok = ok && ::write(fd, "end\n", 4) == 4;
  ::close(fd);
  if (ok) ::rename(tmp, g_out_path);
}

void* reporter(void*) {
  pthread_setname_np(pthread_self(), "alloc-counter");
  for (std::uint64_t seq = 1;; ++seq) {
    write_snapshot(seq);
    timespec ts{g_period_ms / 1000, (g_period_ms % 1000) * 1000000L};
    while (::nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
  }
  return nullptr;
}

__attribute__((constructor)) void start_reporter() {
  g_out_path = std::getenv("UVDAR_ALLOC_COUNTER_OUT");
  if (!g_out_path || !*g_out_path) return;
  if (const char* p = std::getenv("UVDAR_ALLOC_COUNTER_PERIOD_MS")) g_period_ms = std::max(10L, std::atol(p));
  pthread_t t;
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setdetachstate(&attr, PTHREAD_CREATE_DETACHED);
  pthread_create(&t, &attr, reporter, nullptr);
  pthread_attr_destroy(&attr);
}

}  // namespace
#endif
