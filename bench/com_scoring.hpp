#pragma once
// Scores the messages a mode decoded (FrameResult::messages) against what the fake
// transmitters sent, per distance step and transmitter: what the seed thesis asks of
// UVDAR-COM (communication range, bit error rate, data rate), for both framings.
//
// - sent: frames whose whole transmission lies inside the step (from the transmitter's
//   own, drifting, message clock);
// - correct: decoded frames equal to a frame that transmitter sends, matched to it by
//   target (ours) or by image position (UVDAR's: its LEDs carry no ID while it talks);
// - corrupted: decoded frames near a transmitter (or of its target) that it never sent:
//   accepted although wrong;
// - frame error rate = 1 - min(correct, sent) / sent;
// - bit error rate implied by it for independent bit errors: 1 - (1 - FER)^(1 / bits per frame);
// - goodput: payload bits of the correct frames per second (ours: the payload bytes;
//   UVDAR's: the data bits without the 2-bit uav id).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "fakes/scenario.hpp"
#include "fakes/scene.hpp"
#include "pipeline/camera_pipeline.hpp"

namespace uvdar::bench {

struct ComRow {
  std::string scenario, mode;
  int step = 0, transmitter = 0;
  double distance_m = 0;
  std::string framing;          // "uvdar" / "ours"
  double clock_ppm = 0;
  std::uint64_t sent = 0, correct = 0, corrupted = 0;
  double air_bits_per_frame = 0;  // mean bits on air per frame sent (UVDAR: with separator; ours: data bits)
  double payload_bits = 0;        // of the correct frames
  double seconds = 0;             // the step's length
  [[nodiscard]] double fer() const { return sent ? 1.0 - double(std::min(correct, sent)) / double(sent) : 0.0; }
  [[nodiscard]] double implied_ber() const;
  [[nodiscard]] double goodput_bps() const { return seconds > 0 ? payload_bits / seconds : 0.0; }
};

class ComScorer {
 public:
  // ids_per_target: how the pipeline groups signals into drones (a message's target).
  ComScorer(const fakes::Scenario& scenario, const fakes::SceneModel& scene, bool short_run, std::string mode,
            int ids_per_target);
  void add(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth, const pipeline::FrameResult& result);
  [[nodiscard]] std::vector<ComRow> rows() const;
  [[nodiscard]] bool any() const { return !talkers_.empty(); }
  // Frames accepted although no transmitter of that framing is in the scene (noise, glints,
  // LEDs blinking ID codes): every one of them is a corrupted frame accepted.
  [[nodiscard]] std::uint64_t phantom_uvdar() const { return phantom_uvdar_; }
  [[nodiscard]] std::uint64_t phantom_ours() const { return phantom_ours_; }

 private:
  struct Count {
    std::uint64_t correct = 0, corrupted = 0;
    double payload_bits = 0;
  };
  int match_uvdar(const pipeline::DecodedMessage& m, const std::vector<fakes::LedTruth>& truth) const;
  const fakes::Scenario& scenario_;
  const fakes::SceneModel& scene_;
  bool short_run_;
  std::string mode_;
  int ids_per_target_;
  std::vector<std::size_t> talkers_;  // transmitters that send messages
  std::map<std::pair<int, std::size_t>, Count> counts_;  // (step, transmitter)
  std::uint64_t phantom_uvdar_ = 0, phantom_ours_ = 0;
};

// Totals over variants for one (scenario, mode, step, transmitter): counts summed, the worst
// variant's frame error rate and corrupted count kept.
struct ComSummary {
  ComRow pooled;
  double worst_fer = 0;
  std::uint64_t worst_corrupted = 0;
  int variants = 0;
};
std::vector<ComSummary> summarize_com(const std::vector<std::vector<ComRow>>& per_variant);

}  // namespace uvdar::bench
