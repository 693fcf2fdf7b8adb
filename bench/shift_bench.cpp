// What the per-frame path pays for the two things docs/architecture.md admits to:
// - the copy of a 10/12/16-bit frame into an 8-bit pool buffer (Aravis Mono10/12/16, V4L2
//   Y10/12/16), next to a plain memcpy of the same frame and a conversion in place;
// - the locks left on the path: GLib's GAsyncQueue (arv_stream_try_pop_buffer and
//   arv_stream_push_buffer are a g_async_queue_try_pop / g_async_queue_push each, under the
//   queue's mutex), uncontended and with a second thread hammering the same queue, and one
//   turn of Asio's reactor (eventfd rung, async_wait re-armed), which locks internally.
// The loops mirror drivers/aravis/aravis_camera.cpp (deliver) and drivers/v4l2/v4l2_camera.cpp.
#include <benchmark/benchmark.h>
#include <glib.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without including it
#include <vector>

#include <boost/asio.hpp>

namespace {

constexpr int kWidth = 752, kHeight = 480;  // the UVDAR camera (mvBlueFOX MLC200wG)
constexpr std::size_t kPixels = std::size_t(kWidth) * kHeight;

std::vector<std::uint16_t> sixteen_bit_frame() {
  std::vector<std::uint16_t> f(kPixels);
  std::uint32_t x = 12345;
  for (auto& p : f) {
    x = x * 1664525u + 1013904223u;
    p = std::uint16_t(x >> 20);  // 12-bit samples
  }
  return f;
}

void shift_to_8(const std::uint16_t* src, std::uint8_t* dst, std::size_t n, int shift) {
  for (std::size_t p = 0; p < n; ++p) dst[p] = std::uint8_t(std::min<unsigned>(src[p] >> shift, 255u));
}

void set_frame_bytes(benchmark::State& state, std::size_t bytes) {
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(bytes));
}

// The reference: copying an 8-bit frame.
void BM_Memcpy8BitFrame(benchmark::State& state) {
  std::vector<std::uint8_t> src(kPixels, 7), dst(kPixels);
  for (auto _ : state) {
    std::memcpy(dst.data(), src.data(), kPixels);
    benchmark::DoNotOptimize(dst.data());
    benchmark::ClobberMemory();
  }
  set_frame_bytes(state, kPixels);
}
BENCHMARK(BM_Memcpy8BitFrame);

// Copying the 16-bit frame as it came (twice the bytes).
void BM_Memcpy16BitFrame(benchmark::State& state) {
  const auto src = sixteen_bit_frame();
  std::vector<std::uint16_t> dst(kPixels);
  for (auto _ : state) {
    std::memcpy(dst.data(), src.data(), kPixels * 2);
    benchmark::DoNotOptimize(dst.data());
    benchmark::ClobberMemory();
  }
  set_frame_bytes(state, kPixels * 2);
}
BENCHMARK(BM_Memcpy16BitFrame);

// What the drivers do: the 16-bit driver buffer shifted into an 8-bit pool buffer.
void BM_Shift16To8IntoPoolBuffer(benchmark::State& state) {
  const auto src = sixteen_bit_frame();
  std::vector<std::uint8_t> dst(kPixels);
  const int shift = int(state.range(0)) - 8;
  for (auto _ : state) {
    shift_to_8(src.data(), dst.data(), kPixels, shift);
    benchmark::DoNotOptimize(dst.data());
    benchmark::ClobberMemory();
  }
  set_frame_bytes(state, kPixels * 2);
}
BENCHMARK(BM_Shift16To8IntoPoolBuffer)->Arg(10)->Arg(12)->Arg(16);

// The alternative: the 8-bit result written over the start of the driver's own buffer
// (safe: pixel p is written after bytes 2p and 2p+1 were read). Restored each time from a
// pristine copy outside the timing.
void BM_Shift16To8InPlace(benchmark::State& state) {
  const auto pristine = sixteen_bit_frame();
  std::vector<std::uint16_t> buf(pristine);
  for (auto _ : state) {
    state.PauseTiming();
    std::memcpy(buf.data(), pristine.data(), kPixels * 2);
    state.ResumeTiming();
    shift_to_8(buf.data(), reinterpret_cast<std::uint8_t*>(buf.data()), kPixels, 4);
    benchmark::DoNotOptimize(buf.data());
    benchmark::ClobberMemory();
  }
  set_frame_bytes(state, kPixels * 2);
}
BENCHMARK(BM_Shift16To8InPlace);

// One frame's worth of Aravis queue traffic: a push (push_buffer) and a pop
// (try_pop_buffer), each under the queue's mutex. Threads(1): nobody else on the queue.
// Threads(2): the second thread does the same on the same queue, as Aravis' stream thread
// does on the other end (the worst case: both always at the queue).
GAsyncQueue* g_queue = nullptr;
void BM_GAsyncQueuePushPop(benchmark::State& state) {
  if (state.thread_index() == 0) g_queue = g_async_queue_new();
  static int item = 0;
  for (auto _ : state) {
    g_async_queue_push(g_queue, &item);
    benchmark::DoNotOptimize(g_async_queue_try_pop(g_queue));
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()));
  // The loop's end is a barrier for all threads: nobody uses the queue any more.
  if (state.thread_index() == 0) g_async_queue_unref(g_queue);
}
BENCHMARK(BM_GAsyncQueuePushPop)->Threads(1)->Threads(2)->UseRealTime();

// The network thread's per-frame turn of the reactor: the tracker rings the eventfd, the
// io_context runs the handler, which reads it and re-arms async_wait (Asio's epoll reactor
// takes its descriptor-state and scheduler mutexes for this).
void BM_AsioEventfdRearm(benchmark::State& state) {
  boost::asio::io_context io(1);
  boost::asio::posix::stream_descriptor fd(io, ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));
  std::uint64_t handled = 0;
  std::function<void()> arm = [&] {
    fd.async_wait(boost::asio::posix::stream_descriptor::wait_read, [&](const boost::system::error_code& ec) {
      if (ec) return;
      std::uint64_t n;
      (void)!::read(fd.native_handle(), &n, sizeof n);
      ++handled;
      arm();
    });
  };
  arm();
  const std::uint64_t one = 1;
  for (auto _ : state) {
    (void)!::write(fd.native_handle(), &one, sizeof one);
    io.run_one();
  }
  benchmark::DoNotOptimize(handled);
  state.SetItemsProcessed(std::int64_t(state.iterations()));
}
BENCHMARK(BM_AsioEventfdRearm);

}  // namespace

BENCHMARK_MAIN();
