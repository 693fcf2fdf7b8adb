// OCamCalib calibration files (calib_results_*.txt): OcamCalibration::parse, then the
// model built from an accepted file, projecting the corners and centre both ways.
#include <cstdlib>
#include <string_view>

#include "pipeline/camera_model.hpp"
#include "pipeline/frame_limits.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace uvdar::pipeline;
  auto r = OcamCalibration::parse(std::string_view(reinterpret_cast<const char*>(data), size), "<fuzz>");
  if (!r.ok()) return 0;
  if (!frame_size_error(r.calib.width, r.calib.height).empty()) std::abort();
  const auto model = make_ocam(r.calib);
  const double w = model->width(), h = model->height();
  const double points[][2] = {{0, 0}, {w - 1, 0}, {0, h - 1}, {w - 1, h - 1}, {w / 2, h / 2}};
  for (const auto& p : points) (void)model->ray_to_pixel(model->pixel_to_ray(p[0], p[1]));
  return 0;
}
