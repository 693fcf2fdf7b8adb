#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/camera_model.hpp"

using namespace uvdar::pipeline;

namespace {
void expect_round_trip(const CameraModel& m, double tolerance_px) {
  for (double y = 10; y < m.height() - 10; y += 37)
    for (double x = 10; x < m.width() - 10; x += 41) {
      const Eigen::Vector3d ray = m.pixel_to_ray(x, y);
      EXPECT_NEAR(ray.norm(), 1.0, 1e-9);
      const auto px = m.ray_to_pixel(ray);
      ASSERT_TRUE(px.has_value()) << x << "," << y;
      EXPECT_NEAR(px->x(), x, tolerance_px) << m.describe() << " at " << x << "," << y;
      EXPECT_NEAR(px->y(), y, tolerance_px) << m.describe() << " at " << x << "," << y;
    }
}
}  // namespace

TEST(CameraModel, OcamCalibFromUvdarFile) {
  auto r = OcamCalibration::load(std::string(UVDAR_SHARED_DIR) + "/data/calib_results_uv_fisheye.txt");
  if (!r.ok()) r = OcamCalibration::parse(builtin_uvdar_fisheye_calibration(), "builtin");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.calib.width, 752);
  EXPECT_EQ(r.calib.height, 480);
  EXPECT_EQ(r.calib.pol.size(), 5u);
  EXPECT_EQ(r.calib.invpol.size(), 12u);
  EXPECT_DOUBLE_EQ(r.calib.xc, 229.58);
  const auto m = make_ocam(r.calib);
  // The centre looks straight ahead; right of centre is +x, below is +y.
  const Eigen::Vector3d c = m->pixel_to_ray(364.43, 229.58);
  EXPECT_NEAR(c.z(), 1.0, 1e-6);
  EXPECT_GT(m->pixel_to_ray(500, 229.58).x(), 0.3);
  EXPECT_GT(m->pixel_to_ray(364.43, 400).y(), 0.3);
  // The reference says about 3.9 mrad per pixel at the centre.
  const double mrad = std::acos(m->pixel_to_ray(365.43, 229.58).dot(c)) * 1000;
  EXPECT_NEAR(mrad, 3.9, 0.1);
  // The shipped inverse polynomial was fitted to within 0.05 px.
  expect_round_trip(*m, 0.06);
}

TEST(CameraModel, BuiltinCalibrationEqualsTheSharedFile) {
  auto shared = OcamCalibration::load(std::string(UVDAR_SHARED_DIR) + "/data/calib_results_uv_fisheye.txt");
  if (!shared.ok()) GTEST_SKIP() << "shared data not present: " << shared.error;
  auto builtin = OcamCalibration::parse(builtin_uvdar_fisheye_calibration(), "builtin");
  ASSERT_TRUE(builtin.ok());
  EXPECT_EQ(shared.calib.pol, builtin.calib.pol);
  EXPECT_EQ(shared.calib.invpol, builtin.calib.invpol);
}

TEST(CameraModel, PinholeAndFisheyeRoundTrip) {
  const Intrinsics k{600, 610, 376, 240};
  expect_round_trip(*make_pinhole(752, 480, k, {-0.25, 0.07, 0.001, -0.0005, -0.01}), 1e-3);
  expect_round_trip(*make_fisheye(752, 480, {300, 300, 376, 240}, {0.05, -0.01, 0.002, -0.0003}), 1e-6);
  // A distortion-free pinhole is the plain projection.
  const auto plain = make_pinhole(752, 480, k, {0, 0, 0, 0, 0});
  const Eigen::Vector3d r = plain->pixel_to_ray(376 + 600, 240);
  EXPECT_NEAR(std::atan2(r.x(), r.z()), M_PI / 4, 1e-9);
}

TEST(CameraModel, OcamParseErrorsNameTheLine) {
  auto r = OcamCalibration::parse("# c\n3 1 2\n", "calib.txt");
  EXPECT_EQ(r.error.rfind("calib.txt:2:", 0), 0u) << r.error;
  r = OcamCalibration::parse("2 1 2\n2 1 2\n1 2 3\n", "calib.txt");
  EXPECT_EQ(r.error.rfind("calib.txt:3:", 0), 0u) << r.error;
  r = OcamCalibration::parse("2 1 2\n2 1 x\n", "calib.txt");
  EXPECT_EQ(r.error.rfind("calib.txt:2:", 0), 0u) << r.error;
  r = OcamCalibration::parse("2 1 2\n", "calib.txt");
  EXPECT_NE(r.error.find("incomplete"), std::string::npos);
}
