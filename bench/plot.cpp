#include "bench/plot.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace uvdar::bench {

namespace {

struct Point {
  double x, y;
};

double x_of(const ScoreRow& r, bool against_snr) { return against_snr ? r.snr_median : r.distance_m; }

// Rows of one mode merged by x (distance or SNR): error rate over all entries, presence averaged.
std::map<std::string, std::pair<std::vector<Point>, std::vector<Point>>> series(const std::vector<ScoreRow>& rows,
                                                                                bool against_snr) {
  struct Acc {
    double entries = 0, errors = 0, presence = 0, n = 0;
  };
  std::map<std::string, std::map<double, Acc>> acc;
  for (const ScoreRow& r : rows) {
    if (std::isnan(x_of(r, against_snr))) continue;
    Acc& a = acc[r.mode][x_of(r, against_snr)];
    a.entries += double(r.entries);
    a.errors += double(r.errors);
    if (!std::isnan(r.presence_mean)) {
      a.presence += r.presence_mean;
      a.n += 1;
    }
  }
  std::map<std::string, std::pair<std::vector<Point>, std::vector<Point>>> out;
  for (const auto& [mode, by_d] : acc)
    for (const auto& [d, a] : by_d) {
      if (a.entries > 0) out[mode].first.push_back({d, a.errors / a.entries});  // no entries: no point
      if (a.n > 0) out[mode].second.push_back({d, a.presence / a.n});
    }
  return out;
}

void panel(cv::Mat& img, cv::Rect area, const std::string& label, const std::string& x_label, double x_max, double x_grid,
           const std::map<std::string, std::vector<Point>>& lines) {
  static const cv::Scalar kColours[] = {{200, 60, 30}, {30, 140, 30}, {30, 30, 200}, {160, 40, 160}, {0, 140, 200}};
  const cv::Scalar axis(60, 60, 60), grid(225, 225, 225);
  const int left = area.x + 55, right = area.x + area.width - 15, top = area.y + 30, bottom = area.y + area.height - 45;
  auto px = [&](double x, double y) {
    return cv::Point(int(left + (right - left) * x / x_max), int(bottom - (bottom - top) * std::clamp(y, 0.0, 1.0)));
  };
  for (int k = 0; k <= 4; ++k) {
    const double y = k / 4.0;
    cv::line(img, px(0, y), px(x_max, y), grid, 1);
    cv::putText(img, cv::format("%.2f", y), {area.x + 8, px(0, y).y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1, cv::LINE_AA);
  }
  for (double x = 0; x <= x_max + 1e-9; x += x_grid) {
    cv::line(img, px(x, 0), px(x, 1), grid, 1);
    cv::putText(img, cv::format("%.0f", x), {px(x, 0).x - 6, bottom + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1, cv::LINE_AA);
  }
  cv::rectangle(img, {left, top}, {right, bottom}, axis, 1);
  cv::putText(img, label, {left, top - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, axis, 1, cv::LINE_AA);
  cv::putText(img, x_label, {(left + right) / 2 - 40, bottom + 34}, cv::FONT_HERSHEY_SIMPLEX, 0.45, axis, 1, cv::LINE_AA);
  int i = 0, legend_y = top + 18;
  for (const auto& [mode, pts] : lines) {
    const cv::Scalar c = kColours[i++ % 5];
    for (std::size_t k = 0; k < pts.size(); ++k) {
      cv::circle(img, px(pts[k].x, pts[k].y), 3, c, cv::FILLED, cv::LINE_AA);
      if (k) cv::line(img, px(pts[k - 1].x, pts[k - 1].y), px(pts[k].x, pts[k].y), c, 2, cv::LINE_AA);
    }
    cv::line(img, {right - 110, legend_y - 4}, {right - 90, legend_y - 4}, c, 2, cv::LINE_AA);
    cv::putText(img, mode, {right - 85, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, c, 1, cv::LINE_AA);
    legend_y += 18;
  }
}

}  // namespace

std::string write_plot(const std::string& path, const std::string& title, const std::vector<ScoreRow>& rows,
                       bool against_snr) {
  const auto s = series(rows, against_snr);
  const double x_grid = against_snr ? 10 : 5;
  double x_max = x_grid;
  for (const ScoreRow& r : rows)
    if (!std::isnan(x_of(r, against_snr))) x_max = std::max(x_max, std::ceil(x_of(r, against_snr) / x_grid) * x_grid);
  const std::string x_label = against_snr ? "integrated SNR" : "distance (m)";
  std::map<std::string, std::vector<Point>> errors, presence;
  for (const auto& [mode, p] : s) {
    errors[mode] = p.first;
    presence[mode] = p.second;
  }
  cv::Mat img(440, 1000, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(img, title, {15, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {20, 20, 20}, 1, cv::LINE_AA);
  panel(img, {0, 30, 500, 410}, "error rate", x_label, x_max, x_grid, errors);
  panel(img, {500, 30, 500, 410}, "presence (right ID at the LED)", x_label, x_max, x_grid, presence);
  if (!cv::imwrite(path, img)) return "cannot write " + path;
  return {};
}

}  // namespace uvdar::bench
