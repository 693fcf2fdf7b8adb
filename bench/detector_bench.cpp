// Detector cost per frame beside memcpy of the same frame and OpenCV's threshold +
// connected components, and the whole per-frame pipeline (detector, tracker, decoder,
// bearings), inline and through the threaded rings.
#include <benchmark/benchmark.h>

#include <cstring>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "bench/bench_frames.hpp"
#include "pipeline/blink_discovery.hpp"
#include "pipeline/adaptive_detector.hpp"
#include "pipeline/camera_pipeline.hpp"
#include "pipeline/frame_pool.hpp"
#include "pipeline/static_detector.hpp"

using namespace uvdar;

namespace {

struct Size {
  int w, h;
};
constexpr Size kSizes[] = {{752, 480}, {1920, 1200}};

const bench::BenchFrame& frame_for(const benchmark::State& s) {
  static std::vector<bench::BenchFrame> frames = [] {
    std::vector<bench::BenchFrame> v;
    for (const Size& sz : kSizes)
      for (bool bright : {false, true}) v.push_back(bench::make_frame(sz.w, sz.h, bright));
    return v;
  }();
  return frames[std::size_t(s.range(0) * 2 + s.range(1))];
}

void label(benchmark::State& s) {
  const Size sz = kSizes[s.range(0)];
  s.SetLabel(std::to_string(sz.w) + "x" + std::to_string(sz.h) + (s.range(1) ? " bright" : " dark"));
  s.SetBytesProcessed(std::int64_t(s.iterations()) * sz.w * sz.h);
}

void BM_Memcpy(benchmark::State& s) {
  const auto& f = frame_for(s);
  std::vector<std::uint8_t> dst(f.px.size());
  for (auto _ : s) {
    std::memcpy(dst.data(), f.px.data(), f.px.size());
    benchmark::DoNotOptimize(dst.data());
    benchmark::ClobberMemory();
  }
  label(s);
}

// The same two with the frame coming from beyond L2, as a freshly delivered camera buffer
// does: each iteration takes the next of kColdCopies copies of the frame (16 x 361 kB at
// 752x480 is four times this machine's 2 MB L2 per core), and memcpy writes to the next of
// as many destinations, so neither loop finds its bytes in L2. The warm pair above keeps
// both the frame and memcpy's destination in L2 (722 kB in all); compare within a pair.
constexpr std::size_t kColdCopies = 16;
const std::vector<std::vector<std::uint8_t>>& cold_copies(const benchmark::State& s) {
  static std::vector<std::vector<std::uint8_t>> copies[2];
  auto& c = copies[s.range(1)];
  if (c.empty()) c.assign(kColdCopies, frame_for(s).px);
  return c;
}

void BM_MemcpyCold(benchmark::State& s) {
  const auto& src = cold_copies(s);
  std::vector<std::vector<std::uint8_t>> dst(kColdCopies, std::vector<std::uint8_t>(src[0].size()));
  std::size_t k = 0;
  for (auto _ : s) {
    std::memcpy(dst[k].data(), src[k].data(), src[k].size());
    benchmark::DoNotOptimize(dst[k].data());
    benchmark::ClobberMemory();
    k = (k + 1) % kColdCopies;
  }
  label(s);
}

void BM_DetectorSimdCold(benchmark::State& s) {
  const auto& f = frame_for(s);
  const auto& src = cold_copies(s);
  pipeline::StaticDetector det({}, f.width, f.height);
  pipeline::DetectedFrame out;
  std::size_t k = 0;
  for (auto _ : s) {
    det.detect({src[k].data(), f.width, f.height, f.width}, out);
    benchmark::DoNotOptimize(out.count);
    k = (k + 1) % kColdCopies;
  }
  s.counters["spots"] = out.count;
  label(s);
}

void run_detector(benchmark::State& s, bool reference) {
  const auto& f = frame_for(s);
  pipeline::StaticDetector det({}, f.width, f.height);
  pipeline::DetectedFrame out;
  const pipeline::FrameView view{f.px.data(), f.width, f.height, f.width};
  for (auto _ : s) {
    if (reference) det.detect_reference(view, out);
    else det.detect(view, out);
    benchmark::DoNotOptimize(out.count);
  }
  s.counters["spots"] = out.count;
  label(s);
}
void BM_DetectorSimd(benchmark::State& s) { run_detector(s, false); }
void BM_DetectorScalarReference(benchmark::State& s) { run_detector(s, true); }

// What a plain OpenCV binarization would cost: UVDAR's threshold, then labelling.
// Local mode's whole-frame search for newly lit spots (pipeline/blink_discovery.hpp): two
// frames alternating (30 LEDs each, different places), so every call sees rises; compare
// with BM_Memcpy at the same size.
void BM_BlinkDiscovery(benchmark::State& s) {
  const Size sz = kSizes[s.range(0)];
  const bench::BenchFrame a = bench::make_frame(sz.w, sz.h, s.range(1) != 0, 30, 3);
  const bench::BenchFrame b = bench::make_frame(sz.w, sz.h, s.range(1) != 0, 30, 4);
  pipeline::BlinkDiscovery disc(pipeline::AdaptiveParams{}.discovery_snr, sz.w, sz.h, {});
  pipeline::DetectedFrame out;
  bool odd = false;
  for (auto _ : s) {
    const bench::BenchFrame& f = odd ? b : a;
    odd = !odd;
    out.count = 0;
    disc.process({f.px.data(), f.width, f.height, f.width}, nullptr, out);
    benchmark::DoNotOptimize(out.count);
  }
  label(s);
}

void BM_OpenCvThresholdConnectedComponents(benchmark::State& s) {
  const auto& f = frame_for(s);
  const cv::Mat src(f.height, f.width, CV_8UC1, const_cast<std::uint8_t*>(f.px.data()));
  cv::Mat bin(f.height, f.width, CV_8UC1), labels(f.height, f.width, CV_32S), stats, centroids;
  int n = 0;
  for (auto _ : s) {
    cv::threshold(src, bin, 50, 255, cv::THRESH_BINARY);
    n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
    benchmark::DoNotOptimize(n);
  }
  s.counters["components"] = n;
  label(s);
}

// The ROI stage alone with 20 tracked points (20 ROIs of 40x40) on a dark frame with dim
// LEDs, per mode, beside OpenCV doing the same 20 ROIs with Otsu + connected components.
struct RoiFixture {
  bench::BenchFrame f = bench::make_frame(752, 480, false, 0);
  pipeline::Predictions pred;
  RoiFixture() {
    for (int i = 0; i < 20; ++i) {
      const double cx = 40 + 34 * i, cy = 100 + 13 * i;
      for (int y = int(cy) - 3; y <= int(cy) + 3; ++y)
        for (int x = int(cx) - 3; x <= int(cx) + 3; ++x)
          f.px[std::size_t(y) * 752 + x] = std::uint8_t(std::min(255.0, f.px[std::size_t(y) * 752 + x] + 30 * std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / 1.28)));
      pred.points[pred.count++] = {float(cx), float(cy), -1, std::uint32_t(i)};
    }
  }
};

void run_adaptive(benchmark::State& s, pipeline::DetectorMode mode) {
  static RoiFixture fx;
  pipeline::AdaptiveDetector ad(mode, {}, 752, 480);
  pipeline::DetectedFrame out;
  std::uint32_t points = 0;
  out.meta.trigger_seq = fx.pred.for_seq;
  for (auto _ : s) {
    out.count = 0;
    ad.process({fx.f.px.data(), 752, 480, 752}, fx.pred, out);
    ad.probe({fx.f.px.data(), 752, 480, 752}, fx.pred, out);  // local mode: the probes too
    points = out.count;
    benchmark::DoNotOptimize(points);
    benchmark::DoNotOptimize(out.probe_count);
  }
  s.counters["points"] = points;
  s.counters["probes"] = out.probe_count;
  s.SetLabel("20 ROIs of 40x40");
}

// The probes alone where they cost most: 21 predictions in 7 clusters of three LEDs 2 px
// apart (far drones), each cluster one joint fit of amplitudes and positions.
void BM_ProbesClustersOfThree(benchmark::State& s) {
  static RoiFixture fx;
  pipeline::Predictions pred;
  for (int c = 0; c < 7; ++c)
    for (int k = 0; k < 3; ++k)
      pred.points[pred.count++] = {float(60 + 90 * c + 2.1 * k), float(120 + 30 * c), -1, std::uint32_t(3 * c + k)};
  pipeline::AdaptiveDetector ad(pipeline::DetectorMode::kLocal, {}, 752, 480);
  pipeline::DetectedFrame out;
  out.meta.trigger_seq = pred.for_seq;
  for (auto _ : s) {
    ad.probe({fx.f.px.data(), 752, 480, 752}, pred, out);
    benchmark::DoNotOptimize(out.probe_count);
  }
  s.counters["probes"] = out.probe_count;
  s.SetLabel("7 clusters x 3 LEDs");
}
void BM_RoisLocal(benchmark::State& s) { run_adaptive(s, pipeline::DetectorMode::kLocal); }
void BM_RoisThesisOtsu(benchmark::State& s) { run_adaptive(s, pipeline::DetectorMode::kOtsu); }
void BM_RoisThesisKl(benchmark::State& s) { run_adaptive(s, pipeline::DetectorMode::kKl); }

void BM_RoisOpenCvOtsuConnectedComponents(benchmark::State& s) {
  static RoiFixture fx;
  const cv::Mat frame(480, 752, CV_8UC1, fx.f.px.data());
  cv::Mat bin, labels, stats, centroids;
  int n = 0;
  for (auto _ : s) {
    n = 0;
    for (std::uint32_t i = 0; i < fx.pred.count; ++i) {
      const cv::Rect r(int(fx.pred.points[i].x) - 20, int(fx.pred.points[i].y) - 20, 40, 40);
      cv::threshold(frame(r), bin, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
      n += cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S) - 1;
    }
    benchmark::DoNotOptimize(n);
  }
  s.counters["components"] = n;
  s.SetLabel("20 ROIs of 40x40");
}

// Detector + tracker + decoder + bearings on one thread, frames of four blinking LEDs.
void BM_PipelineInline(benchmark::State& s) {
  const pipeline::CodeBook book = pipeline::CodeBook::builtin_l12();
  std::vector<bench::BenchFrame> frames;
  for (int k = 0; k < 12; ++k) {
    bench::BenchFrame f = bench::make_frame(752, 480, false, 0);
    for (int led = 0; led < 4; ++led) {
      if (!book.code(led)[k]) continue;
      const double cx = 200 + 100 * led, cy = 240;
      for (int y = 236; y <= 244; ++y)
        for (int x = int(cx) - 4; x <= int(cx) + 4; ++x)
          f.px[std::size_t(y) * 752 + x] = std::uint8_t(std::min(255.0, 5 + 200 * std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / 1.62)));
    }
    frames.push_back(std::move(f));
  }
  auto model = pipeline::make_ocam(pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "b").calib);
  pipeline::StaticDetector det({}, 752, 480);
  pipeline::Tracker tracker(book, {}, {});
  pipeline::DetectedFrame d;
  std::uint64_t seq = 0;
  double sink = 0;
  for (auto _ : s) {
    const auto& f = frames[seq % 12];
    det.detect({f.px.data(), 752, 480, 752}, d);
    tracker.update(seq++, {d.points.data(), d.count});
    for (const auto& t : tracker.tracks()) sink += model->pixel_to_ray(t.mx, t.my).x();
  }
  benchmark::DoNotOptimize(sink);
  int decoded = 0;
  for (const auto& t : tracker.tracks()) decoded += t.signal >= 0;
  s.counters["decoded"] = decoded;
  s.SetLabel("752x480, 4 LEDs");
}

// The same through CameraPipeline's threads and rings: submit -> result, one at a time, so
// each iteration includes two hand-offs and their wake-ups.
void BM_PipelineThreadedRoundTrip(benchmark::State& s) {
  const pipeline::CodeBook book = pipeline::CodeBook::builtin_l12();
  bench::BenchFrame f = bench::make_frame(752, 480, false, 4);
  pipeline::FramePool pool(4, 752, 480);
  for (std::size_t i = 0; i < pool.size(); ++i) std::memcpy(pool.data(i), f.px.data(), f.px.size());
  auto model = pipeline::make_ocam(pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "b").calib);
  pipeline::CameraPipeline pipe({}, book, std::move(model));
  pipe.start();
  std::uint64_t seq = 0;
  for (auto _ : s) {
    const int slot = pool.acquire();
    pipeline::FrameHandle h;
    h.view = pool.view(std::size_t(slot));
    h.meta.trigger_seq = seq++;
    h.releaser = &pool;
    h.buffer_index = std::uint32_t(slot);
    (void)pipe.submit(h);
    while (!pipe.results().front()) {
    }
    pipe.results().pop();
  }
  pipe.stop();
  s.SetLabel("752x480, submit -> result");
}

void sizes(benchmark::internal::Benchmark* b) {
  for (int size = 0; size < 2; ++size)
    for (int bright = 0; bright < 2; ++bright) b->Args({size, bright});
}

}  // namespace

BENCHMARK(BM_Memcpy)->Apply(sizes);
BENCHMARK(BM_DetectorSimd)->Apply(sizes);
BENCHMARK(BM_DetectorScalarReference)->Apply(sizes);
BENCHMARK(BM_MemcpyCold)->Args({0, 0})->Args({0, 1});
BENCHMARK(BM_DetectorSimdCold)->Args({0, 0})->Args({0, 1});
BENCHMARK(BM_OpenCvThresholdConnectedComponents)->Apply(sizes);
BENCHMARK(BM_BlinkDiscovery)->Apply(sizes);
BENCHMARK(BM_RoisLocal);
BENCHMARK(BM_ProbesClustersOfThree);
BENCHMARK(BM_RoisThesisOtsu);
BENCHMARK(BM_RoisThesisKl);
BENCHMARK(BM_RoisOpenCvOtsuConnectedComponents);
BENCHMARK(BM_PipelineInline);
BENCHMARK(BM_PipelineThreadedRoundTrip)->UseRealTime();
BENCHMARK_MAIN();
