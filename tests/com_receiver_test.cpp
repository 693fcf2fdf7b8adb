// The message receiver (pipeline/com_receiver.*) on the tracker's samples: UVDAR's framing
// from a drone whose LEDs all carry one stream, ours interleaved with the ID codes (the IDs
// stay), and end to end: fake transmitter -> fake camera -> pipeline -> decoded messages.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "fakes/frame_renderer.hpp"
#include "fakes/scenario.hpp"
#include "fakes/scene.hpp"
#include "pipeline/camera_pipeline.hpp"
#include "pipeline/com_receiver.hpp"
#include "pipeline/tracker.hpp"

namespace {
using namespace uvdar;
using namespace uvdar::pipeline;

CodeBook codes() { return CodeBook::builtin_l12(); }

// A synthetic drone for the tracker: LEDs at fixed pixels, lit by `lit(led, seq)`.
struct Drone {
  std::vector<std::pair<float, float>> leds;
};

template <typename Lit>
void feed(Tracker& tracker, MessageReceiver& rx, const Drone& d, std::uint64_t frames, Lit lit,
          std::vector<DecodedMessage>& got, std::vector<int>* id_frames = nullptr) {
  FrameMessages out;
  std::vector<DetectedPoint> pts;
  for (std::uint64_t seq = 1; seq <= frames; ++seq) {
    pts.clear();
    for (std::size_t i = 0; i < d.leds.size(); ++i)
      if (lit(i, seq)) pts.push_back({d.leds[i].first, d.leds[i].second, 200, 0});
    tracker.update(seq, pts);
    rx.update(seq, tracker, out);
    for (std::uint32_t k = 0; k < out.count; ++k) got.push_back(out.items[k]);
    if (id_frames) {
      int with_id = 0;
      for (const Track& t : tracker.tracks()) with_id += t.signal >= 0 ? 1 : 0;
      id_frames->push_back(with_id);
    }
  }
}

TEST(ComReceiver, DecodesUvdarFramesFromAllLedsOfADrone) {
  const CodeBook book = codes();
  const fakes::TxMessages tx = fakes::make_messages(fakes::MessageFraming::kUvdar, 6, 0, 2, 77, book.length());
  ASSERT_EQ(tx.frames(), 6u);
  Tracker tracker(book, TrackerParams{}, DecoderParams{});
  MessageReceiver rx(book.length(), ComParams{});
  const Drone drone{{{200, 150}, {212, 150}, {206, 160}}};
  // 3 frames per bit, the stream looped; the third LED is hidden half the time (it turns
  // away): the others carry the frame alone then.
  auto lit = [&](std::size_t led, std::uint64_t seq) {
    if (led == 2 && (seq / 400) % 2 == 1) return false;
    return tx.stream[std::size_t((seq / 3) % tx.stream.size())] != 0;
  };
  std::vector<DecodedMessage> got;
  feed(tracker, rx, drone, 3000, lit, got);
  std::map<int, int> seen;
  for (const DecodedMessage& m : got) {
    ASSERT_EQ(m.framing, Framing::kUvdar);
    EXPECT_EQ(m.sender, 2);
    int which = -1;
    for (std::size_t i = 0; i < tx.uvdar.size(); ++i)
      if (tx.uvdar[i] == m.uvdar) which = int(i);
    ASSERT_GE(which, 0) << "a message that was never sent was accepted at seq " << m.seq << ": kind " << int(m.uvdar.kind)
                        << " uav " << int(m.uvdar.uav_id) << " leds " << int(m.leds);
    ++seen[which];
    EXPECT_GE(m.leds, 2);
  }
  // 3000 frames = 1000 bits = about 46 frames of about 22 bits: every message several times.
  const double sent_bits = 3000.0 / 3.0;
  const double loops = sent_bits / double(tx.stream.size());
  for (int i = 0; i < 6; ++i) EXPECT_GE(seen[i], int(loops) - 1) << "message " << i;
  EXPECT_GE(int(got.size()), int(6 * loops) - 7);
}

// Frames lost on the way (a loaded machine's fake camera, a GigE link): the tracker sees a
// jump in the sequence numbers. A UVDAR frame has only a parity bit, so run lengths guessed
// across a gap must not decode. Gaps at random places, about one every 25 frames (the fake
// camera beside stress-ng lost frames in bursts), of 1 frame or of 1-4, on the transmitter's
// nominal clock and on clocks 3 % off (runs of 2-4 frames a bit). Every message accepted
// must be one that was sent; some still arrive (those no gap touched, and with single lost
// frames those where no length the gap allows changes a bit count). Before the first fix (a
// gap continued the run it fell in) 31 of 570 accepted were never sent; a gap of one frame
// at a level change, still trusted (given to one side), let 1-3 wrong ones through on the
// 3 % clocks.
TEST(ComReceiver, LostFramesInsideAUvdarFrameNeverDecodeAsAnotherMessage) {
  const CodeBook book = codes();
  const fakes::TxMessages tx = fakes::make_messages(fakes::MessageFraming::kUvdar, 8, 0, 2, 91, book.length());
  for (const double frames_per_bit : {3.0, 2.9, 3.1}) {
    for (const std::uint32_t max_burst : {1u, 4u}) {
      SCOPED_TRACE("transmitter at " + std::to_string(frames_per_bit) + " frames a bit, bursts of 1-" +
                   std::to_string(max_burst) + " lost frames");
      Tracker tracker(book, TrackerParams{}, DecoderParams{});
      MessageReceiver rx(book.length(), ComParams{});
      const Drone drone{{{200, 150}, {212, 150}, {206, 160}}};
      std::uint32_t rng = 12345;
      auto next = [&] { return rng = rng * 1664525u + 1013904223u; };
      FrameMessages out;
      std::vector<DetectedPoint> pts;
      int wrong = 0, right = 0, lost = 0;
      std::string first_wrong;
      const std::uint64_t frames = 60000;
      for (std::uint64_t seq = 1; seq <= frames; ++seq) {
        if ((next() >> 8) % 25 == 0) {
          const std::uint64_t burst = 1 + (next() >> 8) % max_burst;
          seq += burst - 1;
          lost += int(burst);
          continue;
        }
        pts.clear();
        const auto bit = std::size_t(double(seq) / frames_per_bit) % tx.stream.size();
        if (tx.stream[bit] != 0)
          for (const auto& led : drone.leds) pts.push_back({led.first, led.second, 200, 0});
        tracker.update(seq, pts);
        rx.update(seq, tracker, out);
        for (std::uint32_t k = 0; k < out.count; ++k) {
          const DecodedMessage& m = out.items[k];
          bool sent = false;
          for (const auto& u : tx.uvdar) sent = sent || (u == m.uvdar && m.sender == 2);
          if (sent) {
            ++right;
          } else if (++wrong == 1) {
            first_wrong = "seq " + std::to_string(m.seq) + " kind " + std::to_string(int(m.uvdar.kind)) + " uav " +
                          std::to_string(int(m.uvdar.uav_id));
          }
        }
      }
      EXPECT_EQ(wrong, 0) << "messages never sent were accepted (first: " << first_wrong << "), " << right
                          << " right, " << lost << " frames lost";
      // About 22 bits a frame, 66 camera frames: at this loss rate a gap touches most frames.
      // A single lost frame hides at most one edge, and mostly cannot change a bit count:
      // most frames still arrive (those where it could are dropped). Bursts break the runs.
      const double sent = double(frames) / frames_per_bit / double(tx.stream.size()) * double(tx.frames());
      EXPECT_GE(right, int(sent * (max_burst == 1 ? 0.5 : 0.04))) << "of about " << sent << " sent, " << lost
                                                                  << " frames lost";
    }
  }
}

// Two UVDAR drones side by side (4 LEDs and 2, 38 px apart, different streams) and, now and
// then, a glint between them for 3 frames (its track coasts 10 more): for about 13 frames
// the drones' LEDs are one cluster. No camera frame is lost, so nothing is unknown: every
// message decoded without the glint must still be decoded with it, and nothing else. Before
// the fix the merged cluster's oldest track chose its group (here the small drone's), the
// other drone's group missed those frames (a long gap: its frame abandoned) and then lost
// its LEDs to the group that had held them merged.
TEST(ComReceiver, DronesBrieflyInOneClusterStillDecodeEveryMessage) {
  const CodeBook book = codes();
  const fakes::TxMessages tx_small = fakes::make_messages(fakes::MessageFraming::kUvdar, 6, 0, 1, 31, book.length());
  const fakes::TxMessages tx_big = fakes::make_messages(fakes::MessageFraming::kUvdar, 6, 0, 2, 57, book.length());
  const std::vector<std::pair<float, float>> small{{300, 150}, {300, 160}};
  const std::vector<std::pair<float, float>> big{{238, 150}, {244, 160}, {250, 150}, {262, 150}};
  const std::pair<float, float> glint{281, 150};  // 19 px from both: links the two clusters
  auto run = [&](bool with_glint) {
    Tracker tracker(book, TrackerParams{}, DecoderParams{});
    MessageReceiver rx(book.length(), ComParams{});
    FrameMessages out;
    std::vector<DetectedPoint> pts;
    std::vector<DecodedMessage> got;
    for (std::uint64_t seq = 1; seq <= 6000; ++seq) {
      pts.clear();
      // The small drone's LEDs first: its tracks are the older ones.
      if (tx_small.stream[std::size_t((seq / 3) % tx_small.stream.size())] != 0)
        for (const auto& p : small) pts.push_back({p.first, p.second, 200, 0});
      if (tx_big.stream[std::size_t((seq / 3 + 7) % tx_big.stream.size())] != 0)
        for (const auto& p : big) pts.push_back({p.first, p.second, 200, 0});
      if (with_glint && seq % 150 >= 100 && seq % 150 < 103) pts.push_back({glint.first, glint.second, 200, 0});
      tracker.update(seq, pts);
      rx.update(seq, tracker, out);
      for (std::uint32_t k = 0; k < out.count; ++k) got.push_back(out.items[k]);
    }
    return got;
  };
  auto sent_by = [](const fakes::TxMessages& tx, const DecodedMessage& m) {
    for (const auto& u : tx.uvdar)
      if (u == m.uvdar) return true;
    return false;
  };
  auto describe = [](const std::vector<DecodedMessage>& v) {
    std::map<std::pair<int, std::uint64_t>, int> by;  // (sender, seq) -> count
    for (const DecodedMessage& m : v) ++by[{int(m.sender), m.seq}];
    return by;
  };
  const std::vector<DecodedMessage> clear = run(false), glinted = run(true);
  int per_sender[3] = {0, 0, 0};
  for (const DecodedMessage& m : clear) {
    ASSERT_TRUE(m.sender == 1 || m.sender == 2);
    ++per_sender[m.sender];
  }
  // 6000 frames = 2000 bits: about 90 frames each; all but those at the loop's start.
  ASSERT_GE(per_sender[1], 80);
  ASSERT_GE(per_sender[2], 80);
  for (const DecodedMessage& m : glinted) {
    const bool sent = (m.sender == 1 && sent_by(tx_small, m)) || (m.sender == 2 && sent_by(tx_big, m));
    EXPECT_TRUE(sent) << "a message never sent was accepted at seq " << m.seq << " (sender " << m.sender << ")";
  }
  const auto want = describe(clear), have = describe(glinted);
  int missing = 0, extra = 0;
  for (const auto& [key, count] : want) {
    const auto it = have.find(key);
    missing += std::max(0, count - (it == have.end() ? 0 : it->second));
  }
  for (const auto& [key, count] : have) {
    const auto it = want.find(key);
    extra += std::max(0, count - (it == want.end() ? 0 : it->second));
  }
  EXPECT_EQ(missing, 0) << "of " << clear.size() << " decoded without the glint";
  EXPECT_EQ(extra, 0) << "decoded with the glint only";
}

// Our framing's LED bits come from fakes::ours_led_bit (what the fake transmitter renders):
// superframes of 2L bits, the arm's code then a data period of L bits (pilots at 0 and L/2,
// the data bits between), one bit per frame.
TEST(ComReceiver, DecodesOursAndKeepsTheIdsThroughTheDataPeriods) {
  const CodeBook book = codes();
  const fakes::TxMessages tx = fakes::make_messages(fakes::MessageFraming::kOurs, 4, 4, 0x1234, 5, book.length());
  Tracker tracker(book, TrackerParams{}, DecoderParams{});
  MessageReceiver rx(book.length(), ComParams{});
  const Drone drone{{{300, 200}, {330, 200}, {330, 230}, {300, 230}}};  // signals 4-7: target 1
  const long long phase = 7;  // the transmitter's bit clock is not aligned with seq
  auto lit = [&](std::size_t led, std::uint64_t seq) { return fakes::ours_led_bit(book, tx, 4 + int(led), (long long)seq + phase); };
  std::vector<DecodedMessage> got;
  std::vector<int> ids;
  const std::uint64_t frames = 6000;
  feed(tracker, rx, drone, frames, lit, got, &ids);
  ASSERT_FALSE(got.empty());
  std::map<int, int> seen;
  for (const DecodedMessage& m : got) {
    ASSERT_EQ(m.framing, Framing::kOurs);
    EXPECT_EQ(m.target, 1);
    EXPECT_EQ(m.sender, 0x1234);
    int which = -1;
    for (std::size_t i = 0; i < tx.ours.size(); ++i)
      if (tx.ours[i] == m.ours) which = int(i);
    ASSERT_GE(which, 0) << "a message that was never sent was accepted";
    ++seen[which];
  }
  // 6000 frames = 250 data periods; the four frames take 32 of them: about 7 loops.
  const double loops = 6000.0 / 24.0 / double(tx.stream.size() / 10);
  for (int i = 0; i < 4; ++i) EXPECT_GE(seen[i], int(loops) - 2) << "message " << i;
  // After the first frame every LED keeps its ID (the data periods are erasures for the ID
  // decoder, not mismatches); the LEDs whose ID was not yet confirmed then take up to 200
  // frames (a noisy track's 15 consistent decodes).
  const std::uint64_t first = got.front().seq;
  int full = 0, after = 0;
  for (std::uint64_t s = first + 200; s <= frames; ++s, ++after) full += ids[std::size_t(s - 1)] == 4 ? 1 : 0;
  EXPECT_EQ(full, after) << full << " of " << after;
  for (const Track& t : tracker.tracks()) EXPECT_EQ(t.signal / 4, 1);
}

// Our framing's frames whose last data bit went out between the transmitter's ticks k_from
// and k_to, and those of `got` decoded after frame `from`; never_sent counts decoded
// messages that no frame carried.
struct FrameTally {
  int sent = 0, received = 0, never_sent = 0;
};
FrameTally tally_frames(const fakes::TxMessages& tx, int L, const std::vector<DecodedMessage>& got, long long k_from,
                        long long k_to, std::uint64_t from) {
  const int periods_per_frame = int(tx.stream.size()) / (L - 2) / int(tx.frames());
  FrameTally f;
  for (long long p = k_from / (2 * L); (p + 1) * 2 * L <= k_to; ++p) f.sent += (p + 1) % periods_per_frame == 0;
  for (const DecodedMessage& m : got) {
    bool was_sent = false;
    for (const auto& o : tx.ours) was_sent |= o == m.ours;
    f.never_sent += was_sent ? 0 : 1;
    f.received += was_sent && m.seq > from ? 1 : 0;
  }
  return f;
}

// A transmitter whose clock drifts 3000 ppm against the trigger slips a bit every 333
// frames: a fast clock skips one (no frame sees it), a slow one shows one twice. A frame
// (7 data periods, 168 frames) has one slip inside it about half of the time. The tracker
// follows the data periods' boundary, and the receiver reads a frame across the slip
// (MessageReceiver::ours_try_frames): every frame sent after frame 1000 is received (48 of
// 48 both ways, about half of them read across a slip), none wrong. Before that reading 12
// (fast) and 7 (slow) of the 48 came.
TEST(ComReceiver, OursReadsFramesAcrossADriftingTransmittersClockSlips) {
  const CodeBook book = codes();
  const int L = book.length();
  const fakes::TxMessages tx = fakes::make_messages(fakes::MessageFraming::kOurs, 3, 2, 42, 9, L);
  for (const double drift : {1.003, 0.997}) {
    SCOPED_TRACE(drift > 1 ? "fast clock: skipped bits" : "slow clock: doubled bits");
    Tracker tracker(book, TrackerParams{}, DecoderParams{});
    MessageReceiver rx(L, ComParams{});
    const Drone drone{{{100, 300}, {125, 300}}};
    const auto tx_bit = [&](std::uint64_t seq) { return (long long)std::floor(double(seq) * drift + 0.5); };
    auto lit = [&](std::size_t led, std::uint64_t seq) { return fakes::ours_led_bit(book, tx, int(led), tx_bit(seq)); };
    std::vector<DecodedMessage> got;
    std::vector<int> ids;
    const std::uint64_t frames = 9000, from = 1000;
    feed(tracker, rx, drone, frames, lit, got, &ids);
    // The frames whose last data bit went out between frames `from` and the end.
    const FrameTally f = tally_frames(tx, L, got, tx_bit(from), tx_bit(frames), from);
    EXPECT_EQ(f.never_sent, 0) << "a message that was never sent was accepted";
    EXPECT_GE(f.sent, 45);
    EXPECT_GE(f.received, f.sent - 1) << f.received << " of " << f.sent << " frames";
    EXPECT_LE(f.received, f.sent + 1) << "a frame accepted twice";
    EXPECT_GT(rx.counters().ours_accepted_slipped, 10u) << "read across a slip";

    int full = 0;
    for (std::size_t k = from; k < ids.size(); ++k) full += ids[k] == 2 ? 1 : 0;
    EXPECT_GE(double(full) / double(frames - from), 0.9);
  }
}

// The same drifting clock seen as a camera sees it: each frame's 1 ms exposure (6 % of a bit
// at 60 Hz) integrates the LED's light, so for about 20 frames around each slip it straddles
// a bit boundary and the light is a mix of two bits. A bright LED's core saturates (30 % of
// the exposure lit reads 60 % of its ON light), a dim one reads linearly; the tracker's soft
// bits (local mode) read each against its own levels and mark the mixed ones unsure. Such a
// mix reads as the wrong bit often enough to break a frame; the receiver tries its unsure
// bits both ways (com::ours_flips_passing). With that 30 of 30 frames come both ways (a fast
// clock's and a slow one's), none wrong; with no unsure bit tried (kMaxFlipped = 0) 22 and 19
// of 30 came, and with unsure bits tried but the sync byte checked as read, 27 of 30 (fast).
TEST(ComReceiver, OursReadsFramesWhoseExposuresStraddleABitBoundary) {
  const CodeBook book = codes();
  const int L = book.length();
  const fakes::TxMessages tx = fakes::make_messages(fakes::MessageFraming::kOurs, 3, 2, 42, 9, L);
  TrackerParams tp;
  tp.soft_bits = true;
  for (const double drift : {1.003, 0.997}) {
    SCOPED_TRACE(drift > 1 ? "fast clock" : "slow clock");
    Tracker tracker(book, tp, DecoderParams{});
    MessageReceiver rx(L, ComParams{});
    const std::array<std::pair<float, float>, 2> leds{{{100, 300}, {125, 300}}};
    const std::array<float, 2> on_amplitude{400, 160};
    const double exposure = 0.06, phase = 0.37;  // in ticks of the transmitter's clock
    const auto tx_bit = [&](double t) { return (long long)std::floor(t * drift + phase); };
    // The share of frame seq's exposure in which LED `led` was lit.
    const auto lit_share = [&](std::size_t led, std::uint64_t seq) {
      const double t0 = double(seq) * drift + phase;
      return fakes::ours_lit_share(book, tx, int(led), t0, t0 + exposure);
    };
    const auto light = [&](std::size_t led, double share) {
      const double seen = led == 0 ? 1 - std::pow(1 - share, 2.5) : share;  // LED 0 saturates
      return float(on_amplitude[led] * seen);
    };
    std::vector<DecodedMessage> got;
    FrameMessages out;
    std::vector<DetectedPoint> pts;
    std::vector<Probe> probes;
    const std::uint64_t frames = 6000, from = 1000;
    for (std::uint64_t seq = 1; seq <= frames; ++seq) {
      pts.clear();
      probes.clear();
      for (std::size_t i = 0; i < leds.size(); ++i) {
        const float a = light(i, lit_share(i, seq));
        if (a > 50) pts.push_back({leds[i].first, leds[i].second, std::uint16_t(a), 0});
      }
      for (const Track& t : tracker.tracks()) {
        const std::size_t i = std::abs(t.x - leds[0].first) < std::abs(t.x - leds[1].first) ? 0 : 1;
        probes.push_back({t.id, light(i, lit_share(i, seq)), 2.0f, leds[i].first, leds[i].second});
      }
      tracker.update(seq, pts, probes);
      rx.update(seq, tracker, out);
      for (std::uint32_t k = 0; k < out.count; ++k) got.push_back(out.items[k]);
    }
    const FrameTally f = tally_frames(tx, L, got, tx_bit(double(from)), tx_bit(double(frames)), from);
    EXPECT_EQ(f.never_sent, 0) << "a message that was never sent was accepted";
    EXPECT_GE(f.sent, 24);
    EXPECT_GE(f.received, f.sent - 1) << f.received << " of " << f.sent << " frames";
    EXPECT_LE(f.received, f.sent + 1) << "a frame accepted twice";
    EXPECT_GT(rx.counters().ours_accepted_flipped, 2u) << "read with an unsure bit the other way";
  }
}

TEST(ComReceiver, AllocatesNothingPerFrame) {
  const CodeBook book = codes();
  const fakes::TxMessages ours = fakes::make_messages(fakes::MessageFraming::kOurs, 4, 4, 7, 5, book.length());
  const fakes::TxMessages uv = fakes::make_messages(fakes::MessageFraming::kUvdar, 4, 0, 1, 5, book.length());
  Tracker tracker(book, TrackerParams{}, DecoderParams{});
  MessageReceiver rx(book.length(), ComParams{});
  FrameMessages out;
  std::vector<DetectedPoint> pts;
  pts.reserve(64);
  static test::alloc::ThreadCount before[256], after[256];
  const auto main_count = [](test::alloc::ThreadCount* v, std::size_t n) {
    for (std::size_t i = 0; i < std::min<std::size_t>(n, 256); ++i)
      if (v[i].main) return v[i].allocations;
    return std::uint64_t(0);
  };
  std::size_t nb = 0;
  int decoded = 0;
  for (std::uint64_t seq = 1; seq <= 4000; ++seq) {
    if (seq == 1000) nb = uvdar_alloc_counter_snapshot(before, 256);
    pts.clear();
    for (int i = 0; i < 4; ++i)
      if (fakes::ours_led_bit(book, ours, i, (long long)seq)) pts.push_back({100.0f + 20 * i, 100, 200, 0});
    for (int i = 0; i < 2; ++i)
      if (uv.stream[(seq / 3) % uv.stream.size()]) pts.push_back({500.0f + 10 * i, 300, 200, 0});
    tracker.update(seq, pts);
    rx.update(seq, tracker, out);
    if (seq >= 1000) decoded += int(out.count);
  }
  const std::size_t na = uvdar_alloc_counter_snapshot(after, 256);
  EXPECT_GT(decoded, 10);
  EXPECT_EQ(main_count(after, na), main_count(before, nb)) << "the tracker or the message receiver allocated";
}

// ---- End to end: the fake camera renders transmitters sending messages ---------------------

struct EndToEnd {
  std::vector<DecodedMessage> messages;
  std::uint64_t frames = 0, frames_with_ids = 0;
  std::uint64_t frames_after_first = 0, with_ids_after_first = 0;  // after the first message
  fakes::TxMessages sent;
};

EndToEnd run_fake(const std::string& scenario_toml, std::uint64_t frames, int expected_ids) {
  const fakes::ScenarioResult sr = fakes::parse_scenario(scenario_toml, "test.toml");
  EXPECT_TRUE(sr.ok()) << (sr.errors.empty() ? "" : sr.errors.front());
  const CodeBook book = codes();
  std::shared_ptr<const CameraModel> model = pipeline::make_ocam(
      pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "builtin").calib);
  auto scene = std::make_shared<fakes::SceneModel>(sr.scenario.build(false), book, model);
  fakes::FrameRenderer renderer(scene);
  const int w = renderer.width(), h = renderer.height();
  std::vector<std::uint8_t> frame(std::size_t(w) * h);
  struct Releaser final : BufferReleaser {
    void release(std::uint32_t) override {}
  } releaser;
  CameraPipelineConfig pc;
  pc.width = w;
  pc.height = h;
  pc.lossless = true;
  CameraPipeline pipe(pc, book, model);
  pipe.start();
  EndToEnd r;
  r.sent = scene->scene().transmitters.front().messages;
  std::vector<fakes::LedTruth> truth;
  for (std::uint64_t seq = 0; seq < frames; ++seq) {
    renderer.render(seq, frame.data(), truth);
    FrameHandle handle;
    handle.view = {frame.data(), w, h, w};
    handle.meta.trigger_seq = seq;
    handle.meta.exposure_us = 1000;
    handle.releaser = &releaser;
    while (!pipe.submit(handle)) std::this_thread::sleep_for(std::chrono::microseconds(50));
    FrameResult* res = nullptr;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!(res = pipe.results().front()) && std::chrono::steady_clock::now() < deadline) std::this_thread::yield();
    if (!res) {
      ADD_FAILURE() << "no result for frame " << seq << " within 30 s";
      break;
    }
    for (std::uint32_t k = 0; k < res->messages.count; ++k) r.messages.push_back(res->messages.items[k]);
    int ids = 0;
    for (std::uint32_t k = 0; k < res->count; ++k) ids += res->tracks[k].signal >= 0 ? 1 : 0;
    ++r.frames;
    r.frames_with_ids += ids >= expected_ids ? 1 : 0;
    if (!r.messages.empty()) {
      ++r.frames_after_first;
      r.with_ids_after_first += ids >= expected_ids ? 1 : 0;
    }
    pipe.results().pop();
  }
  pipe.stop();
  return r;
}

TEST(ComEndToEnd, FakeTransmitterSendsOursThroughTheCameraAndThePipeline) {
  const EndToEnd r = run_fake(R"(
seed = 3
[timing]
exposure_us = 1000
[[transmitter]]
distance_m = 8
signals = [8, 9, 10, 11]
clock_ppm = 400
clock_phase_bits = 3.3
message_framing = "ours"
message_count = 3
message_payload_bytes = 3
message_sender = 4242
)",
                              2400, 2);
  ASSERT_EQ(r.sent.ours.size(), 3u);
  ASSERT_FALSE(r.messages.empty()) << "nothing decoded";
  std::map<int, int> seen;
  for (const DecodedMessage& m : r.messages) {
    ASSERT_EQ(m.framing, Framing::kOurs);
    EXPECT_EQ(m.target, 2);
    EXPECT_EQ(m.sender, 4242);
    int which = -1;
    for (std::size_t i = 0; i < r.sent.ours.size(); ++i)
      if (r.sent.ours[i] == m.ours) which = int(i);
    ASSERT_GE(which, 0) << "a corrupted frame was accepted";
    ++seen[which];
  }
  // 2400 frames = 100 data periods; one loop of the three frames is 21 periods.
  for (int i = 0; i < 3; ++i) EXPECT_GE(seen[i], 2) << "message " << i;
  // Before the first frame the receiver does not know this LED interleaves: its IDs come
  // only from the code periods. From then on they stay, but for the clock's slip (400 ppm:
  // one in this run), which costs about 60 frames while the exposure straddles the edges.
  const double after = double(r.with_ids_after_first) / double(r.frames_after_first);
  std::printf("ours end to end: first message at frame %llu, IDs in %.3f of the frames before (all), %.3f after\n",
              (unsigned long long)r.messages.front().seq, double(r.frames_with_ids) / double(r.frames), after);
  EXPECT_GE(after, 0.93);
}

TEST(ComEndToEnd, FakeTransmitterSendsUvdarFramesThroughTheCameraAndThePipeline) {
  const EndToEnd r = run_fake(R"(
seed = 4
[[transmitter]]
distance_m = 6
heading_deg = 20
signals = [0, 1, 2, 3]
clock_ppm = -800
message_framing = "uvdar"
message_count = 6
message_sender = 3
)",
                              2400, 0);
  ASSERT_EQ(r.sent.uvdar.size(), 6u);
  std::map<int, int> seen;
  for (const DecodedMessage& m : r.messages) {
    ASSERT_EQ(m.framing, Framing::kUvdar);
    EXPECT_EQ(m.sender, 3);
    int which = -1;
    for (std::size_t i = 0; i < r.sent.uvdar.size(); ++i)
      if (r.sent.uvdar[i] == m.uvdar) which = int(i);
    ASSERT_GE(which, 0) << "a frame that was never sent was accepted";
    ++seen[which];
  }
  // 2400 frames = 800 bits at 20 bit/s = about 6 loops of the 6 frames.
  for (int i = 0; i < 6; ++i) EXPECT_GE(seen[i], 4) << "message " << i;
}

TEST(ComScenario, BadMessageKeysAreClearErrors) {
  const fakes::ScenarioResult r = fakes::parse_scenario("[[transmitter]]\nmessage_framing = \"morse\"\n", "bad.toml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.errors.front().find("bad.toml:2"), std::string::npos) << r.errors.front();
  EXPECT_NE(r.errors.front().find("\"none\", \"uvdar\" or \"ours\""), std::string::npos) << r.errors.front();
  const fakes::ScenarioResult r2 = fakes::parse_scenario("[[transmitter]]\nmessage_payload_bytes = 9\n", "bad.toml");
  ASSERT_FALSE(r2.ok());
}

}  // namespace
