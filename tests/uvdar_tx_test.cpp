// uvdar-tx: the LED schedule (ours: code periods and data periods; UVDAR's: frames at 3
// edges a bit), its loop on the fake GPIO lines (one level per trigger edge), the receiver
// decoding what the LED showed, and the command line's errors.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "fakes/fake_gpio.hpp"
#include "pipeline/code_book.hpp"
#include "pipeline/com_receiver.hpp"
#include "pipeline/com_schedule.hpp"
#include "tools/uvdar_tx_loop.hpp"

namespace {
using namespace uvdar;
using namespace uvdar::pipeline;

com::OursMessage message(std::uint16_t sender, int len) {
  com::OursMessage m;
  m.sender = sender;
  m.type = 7;
  m.length = std::uint8_t(len);
  for (int i = 0; i < len; ++i) m.payload[std::size_t(i)] = std::uint8_t(0x11 * (i + 3));
  return m;
}

TEST(LedSchedule, OursKeepsTheCodeAndSendsTheFrameInDataPeriods) {
  const CodeBook book = CodeBook::builtin_l12();
  const auto& code = book.code(3);
  const int L = book.length();
  com::LedSchedule s(code, com::TxFraming::kOurs);
  const com::OursMessage m = message(0x4242, 3);
  s.queue(m);
  const int periods = com::ours_frame_periods(3, L);
  std::vector<std::uint8_t> data;
  for (int sf = 0; sf < periods + 2; ++sf)
    for (int p = 0; p < 2 * L; ++p) {
      const bool on = s.next();
      if (p < L) {
        ASSERT_EQ(on, code[std::size_t(p)] != 0) << "code period " << sf << " bit " << p;
      } else if (sf < periods) {
        if (com::ours_is_pilot(p - L, L)) ASSERT_TRUE(on) << "pilot";
        else data.push_back(on);
      } else {
        ASSERT_EQ(on, code[std::size_t(p - L)] != 0) << "nothing queued: the code again";
      }
    }
  com::OursMessage back;
  ASSERT_TRUE(com::ours_decode(data, back));
  EXPECT_EQ(back, m);
  EXPECT_EQ(s.frames_sent(), 1u);
  EXPECT_EQ(s.queued_frames(), 0u);
}

TEST(LedSchedule, UvdarSendsEachBitForThreeEdgesThenIdleStatusFrames) {
  com::UvdarMessage idle;
  idle.uav_id = 2;
  idle.angle_code = 8;
  com::LedSchedule s({}, com::TxFraming::kUvdar, 3, idle);
  com::UvdarMessage v;
  v.kind = com::UvdarKind::kOnePayload;
  v.uav_id = 2;
  v.value = 10;
  s.queue(v);
  const com::AirBits first = com::uvdar_encode(v), then = com::uvdar_encode(idle);
  for (int i = 0; i < first.count; ++i)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(s.next(), first.bits[std::size_t(i)] != 0) << "bit " << i;
  for (int i = 0; i < then.count; ++i)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(s.next(), then.bits[std::size_t(i)] != 0) << "idle bit " << i;
  EXPECT_EQ(s.frames_sent(), 1u);  // a frame counts once its last bit has been shown
  s.next();
  EXPECT_EQ(s.frames_sent(), 2u);
}

// One level per trigger edge on the fake lines; the receiver, fed that LED as a tracked
// point, decodes the queued frame and the LED keeps its ID.
TEST(UvdarTx, DrivesTheLedLineOnEveryEdgeAndTheReceiverDecodesIt) {
  const CodeBook book = CodeBook::builtin_l12();
  const int L = book.length();
  com::LedSchedule schedule(book.code(5), com::TxFraming::kOurs);
  const com::OursMessage m = message(77, 4);
  for (int k = 0; k < 3; ++k) schedule.queue(m);
  fakes::FakeEdgeSource clock;
  fakes::FakeOutputLine led;
  ASSERT_EQ(clock.open(drivers::gpio::EdgeSelect::kRising), "");
  ASSERT_EQ(led.open(), "");
  const std::uint64_t edges = std::uint64_t(2 * L) * std::uint64_t(3 * com::ours_frame_periods(4, L) + 30);
  std::vector<bool> levels;
  std::atomic<bool> stop{false};
  // The fake's ring holds 1024 edges: feed it in batches, as a trigger clock would.
  for (std::uint64_t done = 0; done < edges;) {
    const std::uint64_t batch = std::min<std::uint64_t>(500, edges - done);
    for (std::uint64_t k = 0; k < batch; ++k) ASSERT_TRUE(clock.inject(drivers::EdgeKind::kRising, std::int64_t(done + k + 1) * 16'666'667));
    clock.inject(drivers::EdgeKind::kFalling, 0);  // not selected: must not tick
    const tools::TxLoopResult r = tools::run_tx_loop(clock, led, schedule, batch, stop);
    ASSERT_EQ(r.error, "");
    ASSERT_EQ(r.edges, batch);
    done += batch;
  }
  const auto changes = led.changes();
  ASSERT_EQ(changes.size(), edges) << "one level per rising edge";
  EXPECT_EQ(schedule.frames_sent(), 3u);

  Tracker tracker(book, TrackerParams{}, DecoderParams{});
  MessageReceiver rx(L, ComParams{});
  FrameMessages out;
  int decoded = 0, with_id = 0;
  for (std::uint64_t seq = 1; seq <= edges; ++seq) {
    std::vector<DetectedPoint> pts;
    if (changes[seq - 1].high) pts.push_back({320, 240, 200, 0});
    tracker.update(seq, pts);
    rx.update(seq, tracker, out);
    for (std::uint32_t k = 0; k < out.count; ++k) {
      ASSERT_EQ(out.items[k].framing, Framing::kOurs);
      EXPECT_EQ(out.items[k].ours, m);
      EXPECT_EQ(out.items[k].target, 1);  // signal 5 / 4
      ++decoded;
    }
    if (seq > edges - 30 * std::uint64_t(2 * L) + 200)
      for (const Track& t : tracker.tracks()) with_id += t.signal == 5 ? 1 : 0;
  }
  EXPECT_GE(decoded, 2) << "the first frame may go by while the receiver finds the boundary";
  EXPECT_GT(with_id, 0);
}

struct CliRun {
  int rc = -1;
  std::string out;
};
CliRun run(const std::string& args) {
  CliRun r;
  const std::string cmd = std::string(UVDAR_TX_BIN) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) r.out += buf;
  const int st = pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

TEST(UvdarTxCli, HelpAndClearErrors) {
  CliRun h = run("--help");
  EXPECT_EQ(h.rc, 0);
  EXPECT_NE(h.out.find("usage: uvdar-tx"), std::string::npos);
  struct Case {
    std::string args, says;
  };
  const std::vector<Case> cases = {
      {"", "--trigger-line is required"},
      {"--trigger-line 3", "--led-line is required"},
      {"--trigger-line 3 --led-line 4", "--signal is required"},
      {"--trigger-line 3 --led-line 4 --signal 99", "not in the code book"},
      {"--trigger-line 3 --led-line 4 --framing morse", "--framing must be ours or uvdar"},
      {"--trigger-line 3 --led-line 4 --signal 1 --message 3:abc", "even number of hex digits"},
      {"--trigger-line 3 --led-line 4 --signal 1 --message cafe", "--message needs TYPE:HEX"},
      {"--trigger-line 3 --led-line 4 --signal 1 --status 10", "add --framing uvdar"},
      {"--trigger-line 3 --led-line 4 --framing uvdar --velocity 9", "--velocity needs a number in"},
      {"--trigger-line 3 --led-line 4 --signal 1 --sender 70000", "--sender needs a whole number in 0..65535"},
      {"--bogus", "unknown option '--bogus'"},
  };
  for (const Case& c : cases) {
    const CliRun r = run(c.args);
    EXPECT_EQ(r.rc, 2) << c.args << ": " << r.out;
    EXPECT_NE(r.out.find(c.says), std::string::npos) << c.args << ": " << r.out;
    EXPECT_NE(r.out.find("see uvdar-tx --help"), std::string::npos) << r.out;
  }
  // A chip that does not exist: a runtime error naming the line, exit 1.
  const CliRun g = run("--chip nosuchchip --trigger-line 3 --led-line 4 --signal 1 --edges 1");
  EXPECT_EQ(g.rc, 1) << g.out;
  EXPECT_NE(g.out.find("uvdar-tx: trigger line"), std::string::npos) << g.out;
}

}  // namespace
