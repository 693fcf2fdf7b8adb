// What authentication (protocol 1.2) costs per datagram, beside the unauthenticated
// encoding in the same run (docs/performance.md, docs/protocol.md):
// - encoding a full frame report part (20 targets, the largest datagram) and a small one
//   (end of stream), without and with sealing (crypto_auth, HMAC-SHA-512-256);
// - the daemon's per-subscriber cost of one encoding fanned out: a new sequence number
//   alone (1.1) against a new sequence number, session and tag (1.2);
// - the client's check of a received part: parse, and parse + verify + replay window.
#include <benchmark/benchmark.h>

#include <vector>

#include "protocol/auth.hpp"
#include "protocol/wire.hpp"

namespace {

using namespace uvdar::protocol;

const AuthKey& key() {
  static const AuthKey k = make_key(std::array<std::uint8_t, kKeySize>{1, 2, 3});
  return k;
}

std::vector<TargetRecord> full_part() {
  std::vector<TargetRecord> t(kTargetsPerDatagram);
  for (std::size_t i = 0; i < t.size(); ++i) {
    t[i].track_id = std::uint32_t(i);
    t[i].x = float(i);
    t[i].bearing_body = {1, 0, 0};
  }
  return t;
}

void label(benchmark::State& s, std::size_t bytes) {
  s.SetBytesProcessed(std::int64_t(s.iterations()) * std::int64_t(bytes));
  s.counters["bytes"] = double(bytes);
}

void BM_EncodeFrameReportPart(benchmark::State& s) {
  const auto targets = full_part();
  FrameReportHeader h;
  Datagram d;
  std::size_t n = 0;
  for (auto _ : s) {
    n = encode_frame_report_part(d, 1, h, targets, 0);
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  label(s, n);
}
BENCHMARK(BM_EncodeFrameReportPart);

void BM_EncodeAndSealFrameReportPart(benchmark::State& s) {
  const auto targets = full_part();
  FrameReportHeader h;
  Datagram d;
  std::size_t n = 0;
  for (auto _ : s) {
    n = seal(d, encode_frame_report_part(d, 1, h, targets, 0), key(), 7);
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  label(s, n);
}
BENCHMARK(BM_EncodeAndSealFrameReportPart);

void BM_EncodeEndOfStream(benchmark::State& s) {
  Datagram d;
  std::size_t n = 0;
  for (auto _ : s) {
    n = encode(d, 1, EndOfStream{1, 2, 3});
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  label(s, n);
}
BENCHMARK(BM_EncodeEndOfStream);

void BM_EncodeAndSealEndOfStream(benchmark::State& s) {
  Datagram d;
  std::size_t n = 0;
  for (auto _ : s) {
    n = seal(d, encode(d, 1, EndOfStream{1, 2, 3}), key(), 7);
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  label(s, n);
}
BENCHMARK(BM_EncodeAndSealEndOfStream);

// Per subscriber, for one full part encoded once.
void BM_PerSubscriberPatchSequence(benchmark::State& s) {
  const auto targets = full_part();
  Datagram d;
  const std::size_t n = encode_frame_report_part(d, 0, FrameReportHeader{}, targets, 0);
  std::uint32_t seq = 0;
  for (auto _ : s) {
    patch_sequence({d.data(), n}, ++seq);
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  label(s, n);
}
BENCHMARK(BM_PerSubscriberPatchSequence);

void BM_PerSubscriberReseal(benchmark::State& s) {
  const auto targets = full_part();
  Datagram d;
  const std::size_t n = seal(d, encode_frame_report_part(d, 0, FrameReportHeader{}, targets, 0), key(), 0);
  std::uint32_t seq = 0;
  for (auto _ : s) {
    reseal({d.data(), n}, key(), ++seq, 7);
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  label(s, n);
}
BENCHMARK(BM_PerSubscriberReseal);

// The client's side of one full part: what it does before decoding the targets.
void BM_ParseFrameReportPart(benchmark::State& s) {
  const auto targets = full_part();
  Datagram d;
  const std::size_t n = encode_frame_report_part(d, 0, FrameReportHeader{}, targets, 0);
  for (auto _ : s) {
    Parsed p;
    benchmark::DoNotOptimize(parse_header({d.data(), n}, p));
  }
  label(s, n);
}
BENCHMARK(BM_ParseFrameReportPart);

void BM_ParseVerifyAndWindowFrameReportPart(benchmark::State& s) {
  const auto targets = full_part();
  Datagram d;
  const std::size_t n = seal(d, encode_frame_report_part(d, 0, FrameReportHeader{}, targets, 0), key(), 7);
  ReplayWindow w;
  w.reset(7);
  std::uint32_t seq = 0;
  for (auto _ : s) {
    Parsed p;
    std::uint64_t session = 0;
    benchmark::DoNotOptimize(parse_header({d.data(), n}, p));
    benchmark::DoNotOptimize(verify(p, {d.data(), n}, key(), session));
    benchmark::DoNotOptimize(w.accept(++seq));  // the window of a stream in order
  }
  label(s, n);
}
BENCHMARK(BM_ParseVerifyAndWindowFrameReportPart);

}  // namespace

BENCHMARK_MAIN();
