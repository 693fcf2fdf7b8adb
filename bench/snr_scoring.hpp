#pragma once
// The integrated matched-filter SNR of every LED the bench scores (fakes/led_snr.hpp), per
// distance step, transmitter and signal: the x axis of the receiver's sensitivity curve
// (docs/bench.md, "Sensitivity"). It is a property of the rendered scene, the same for every
// mode, so one meter serves all of them.
#include <cstdint>
#include <map>
#include <tuple>
#include <vector>

#include "bench/scoring.hpp"
#include "fakes/frame_renderer.hpp"
#include "fakes/scenario.hpp"

namespace uvdar::bench {

class SnrMeter {
 public:
  // Samples every `every`-th trigger: the PSF sum costs about as much as drawing the spot.
  SnrMeter(const fakes::Scenario& scenario, bool short_run, const fakes::FrameRenderer& renderer, int every = 4);
  void add(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth);
  // Sets snr (per signal: the median over the step's samples), snr_median, snr_min and
  // snr_max of the rows it has samples for.
  void fill(std::vector<ScoreRow>& rows) const;

 private:
  const fakes::Scenario& scenario_;
  bool short_run_;
  const fakes::FrameRenderer& renderer_;
  int every_;
  std::map<std::tuple<int, int, int>, std::vector<double>> samples_;  // (step, tx, signal)
};

}  // namespace uvdar::bench
