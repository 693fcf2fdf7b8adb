#pragma once
// Plots of a scenario's results: error rate and presence against distance (or, for the
// sensitivity scenario, against the LEDs' integrated SNR), one line per mode, drawn with
// OpenCV and written as PNG.
#include <string>
#include <vector>

#include "bench/scoring.hpp"

namespace uvdar::bench {

// Returns an error, or empty.
std::string write_plot(const std::string& path, const std::string& title, const std::vector<ScoreRow>& rows,
                       bool against_snr = false);

}  // namespace uvdar::bench
