#include "core/perception/calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/perception/range_finder_sim.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTrueK = 0.01;  // 1/m
constexpr double kTrueS = 0.005;

// The target: a 10 x 10 m slab whose top face is the world plane z = 0.
RangeFinderSim targetSim() {
  SimMesh slab;
  slab.geometry = std::make_shared<const Polyhedron>(Polyhedron::box(Eigen::Vector3d(10, 10, 0.1)));
  slab.pose = Pose::Identity();
  slab.pose.translation() = Eigen::Vector3d(0, 0, -0.05);
  return RangeFinderSim({slab}, 0.0);
}

Eigen::Hyperplane<double, 3> targetPlane() {
  return Eigen::Hyperplane<double, 3>(Eigen::Vector3d::UnitZ(), 0.0);
}

// A 160 x 120 camera at height h looking down, tilted about its x axis so that the ranges
// within one map vary too.
CameraModel camera(double h, double tilt) {
  CameraModel c;
  c.width = 160;
  c.height = 120;
  c.fx = c.fy = 200.0;
  c.cx = 79.5;
  c.cy = 59.5;
  c.min_range = 0.3;
  c.max_range = 3.0;
  c.pose = poseFromXyzRpy(Eigen::Vector3d(0, 0, h), Eigen::Vector3d(kPi + tilt, 0, 0));
  return c;
}

RangeSimOptions distorted(double noise_sigma, uint64_t seed) {
  RangeSimOptions options;
  options.seed = seed;
  options.noise_sigma = noise_sigma;
  options.nonlinearity = kTrueK;
  options.scale_error = kTrueS;
  return options;
}

std::vector<DepthMap> calibrationMaps(const RangeFinderSim& sim, double noise_sigma) {
  std::vector<DepthMap> maps;
  const double heights[] = {0.7, 1.2, 1.8, 2.4};
  for (int i = 0; i < 4; ++i) {
    maps.push_back(sim.render(camera(heights[i], 0.1 * i), distorted(noise_sigma, 11 + i)));
  }
  return maps;
}

// True depth of the plane z = 0 at a pixel.
double analyticDepth(const CameraModel& c, int u, int v) {
  const Eigen::Vector3d ray_world = c.pose.linear() * c.unproject(u, v, 1.0);
  return -c.pose.translation().z() / ray_world.z();  // depth: ray scaled to unit z in camera
}

TEST(CalibrateRange, RecoversKnownNonlinearityAndScaleWithoutNoise) {
  const RangeFinderSim sim = targetSim();
  const std::vector<DepthMap> maps = calibrationMaps(sim, 0.0);
  for (const DepthMap& map : maps) ASSERT_GT(map.validCount(), 10000);
  const std::vector<Eigen::Hyperplane<double, 3>> planes(maps.size(), targetPlane());
  const RangeCalibration cal = calibrateRange(maps, planes);
  EXPECT_NEAR(cal.nonlinearity, kTrueK, 1e-4);
  EXPECT_NEAR(cal.scale_error, kTrueS, 1e-4);
  EXPECT_DOUBLE_EQ(cal.mid, 1.65);
  EXPECT_LT(cal.rms_after, 1e-6);
  EXPECT_GT(cal.rms_before, 1e-2);  // measured 14.5 mm
  EXPECT_GT(cal.samples, 40000);
}

TEST(CalibrateRange, RecoversWithinStatisticalToleranceWithNoise) {
  const RangeFinderSim sim = targetSim();
  const double sigma = 0.0005;
  const std::vector<DepthMap> maps = calibrationMaps(sim, sigma);
  const std::vector<Eigen::Hyperplane<double, 3>> planes(maps.size(), targetPlane());
  const RangeCalibration cal = calibrateRange(maps, planes);
  // Least squares with ~7.7e4 samples of range noise ~sigma over a range spread of ~0.6 m
  // gives standard errors ~ sigma / (sqrt(N) * 0.6) ~ 3e-6 for s and a few times that for k
  // (measured: 1.6e-6 and 4.2e-6)
  // (the quadratic column is correlated with the linear one): 5 sigma is < 1e-4.
  EXPECT_LT(cal.scale_error_sigma, 2e-5);
  EXPECT_LT(cal.nonlinearity_sigma, 2e-5);
  EXPECT_GT(cal.nonlinearity_sigma, 0.0);
  EXPECT_NEAR(cal.nonlinearity, kTrueK, 5 * cal.nonlinearity_sigma);
  EXPECT_NEAR(cal.scale_error, kTrueS, 5 * cal.scale_error_sigma);
  // After correction only the noise is left (range noise slightly above sigma off-axis).
  EXPECT_NEAR(cal.rms_after, sigma, 0.2 * sigma);
  EXPECT_GT(cal.rms_before, 3 * sigma);
}

TEST(CalibrateRange, LeavesOutPixelsThatSawSomethingElse) {
  // Blocks standing on the target plane are seen in every map: their pixels are not on the
  // plane, and a plain least-squares fit would be dragged off by them.
  SimMesh slab;
  slab.geometry = std::make_shared<const Polyhedron>(Polyhedron::box(Eigen::Vector3d(10, 10, 0.1)));
  slab.pose = Pose::Identity();
  slab.pose.translation() = Eigen::Vector3d(0, 0, -0.05);
  SimMesh block = slab;
  block.geometry =
      std::make_shared<const Polyhedron>(Polyhedron::box(Eigen::Vector3d(0.2, 0.2, 0.1)));
  block.pose.translation() = Eigen::Vector3d(0.05, 0.02, 0.05);
  const RangeFinderSim sim({slab, block}, 0.0);
  const double sigma = 0.0005;
  const std::vector<DepthMap> maps = calibrationMaps(sim, sigma);
  const std::vector<Eigen::Hyperplane<double, 3>> planes(maps.size(), targetPlane());
  const RangeCalibration cal = calibrateRange(maps, planes);
  EXPECT_GT(cal.outliers, 1000);  // the block's top face in each map
  EXPECT_NEAR(cal.nonlinearity, kTrueK, 5 * cal.nonlinearity_sigma + 1e-5);
  EXPECT_NEAR(cal.scale_error, kTrueS, 5 * cal.scale_error_sigma + 1e-5);
  EXPECT_NEAR(cal.rms_after, sigma, 0.3 * sigma);
}

TEST(CalibrateRange, CorrectedMapOfPlaneAtNewDistanceMatchesAnalyticDepth) {
  const RangeFinderSim sim = targetSim();
  const std::vector<DepthMap> maps = calibrationMaps(sim, 0.0);
  const RangeCalibration cal =
      calibrateRange(maps, std::vector<Eigen::Hyperplane<double, 3>>(maps.size(), targetPlane()));
  const CameraModel c = camera(1.5, 0.25);
  DepthMap map = sim.render(c, distorted(0.0, 99));
  ASSERT_GT(map.validCount(), 10000);
  double raw_error = 0.0, corrected_error = 0.0;
  DepthMap raw = map;
  applyRangeCalibration(map, cal);
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      if (!raw.valid(u, v)) continue;
      ASSERT_TRUE(map.valid(u, v));
      const double truth = analyticDepth(c, u, v);
      raw_error = std::max(raw_error, std::abs(raw.at(u, v) - truth));
      corrected_error = std::max(corrected_error, std::abs(map.at(u, v) - truth));
    }
  }
  EXPECT_LT(corrected_error, 1e-5);
  EXPECT_GT(raw_error, 1e-3);
}

TEST(CalibrateRange, CorrectInvertsTheModel) {
  RangeCalibration cal;
  cal.nonlinearity = kTrueK;
  cal.scale_error = kTrueS;
  cal.mid = 1.65;
  for (double r = 0.3; r <= 3.0; r += 0.1) {
    const double measured = (1 + kTrueS) * (r + kTrueK * (r - 1.65) * (r - 1.65));
    EXPECT_NEAR(cal.correct(measured), r, 1e-12);
  }
  cal.nonlinearity = 0.0;
  EXPECT_NEAR(cal.correct(1.005 * 2.0), 2.0, 1e-12);
}

TEST(CalibrateRange, BadInputThrows) {
  const RangeFinderSim sim = targetSim();
  std::vector<DepthMap> maps = calibrationMaps(sim, 0.0);
  const std::vector<Eigen::Hyperplane<double, 3>> planes(maps.size(), targetPlane());
  EXPECT_THROW(calibrateRange({maps[0]}, {planes[0]}), InputError);
  EXPECT_THROW(calibrateRange(maps, {planes[0], planes[1]}), InputError);
  std::vector<DepthMap> mixed = maps;
  CameraModel small = camera(1.0, 0.0);
  small.width = 80;
  mixed[1] = sim.render(small, distorted(0.0, 5));
  EXPECT_THROW(calibrateRange(mixed, planes), InputError);
  std::vector<DepthMap> empty = maps;
  empty[2] = DepthMap(maps[2].camera());  // all zero: no return
  EXPECT_THROW(calibrateRange(empty, planes), InputError);
  std::vector<Eigen::Hyperplane<double, 3>> bad_planes = planes;
  bad_planes[0] = Eigen::Hyperplane<double, 3>(Eigen::Vector3d(NAN, 0, 1), 0.0);
  EXPECT_THROW(calibrateRange(maps, bad_planes), InputError);
}

// --- sensor-to-robot calibration ----------------------------------------------------------

Pose trueCameraPose() {
  return poseFromXyzRpy(Eigen::Vector3d(0.4, -0.3, 1.6), Eigen::Vector3d(2.9, 0.15, -0.6));
}

// Target positions in the world at 6 seeded random arm configurations, and as measured.
void targetPoints(double noise_sigma, std::vector<Eigen::Vector3d>& in_camera,
                  std::vector<Eigen::Vector3d>& in_world) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> pos(-0.3, 0.3);
  std::normal_distribution<double> noise(0.0, noise_sigma > 0 ? noise_sigma : 1.0);
  const Pose world_to_camera = trueCameraPose().inverse();
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector3d w(0.5 + pos(rng), pos(rng), 0.3 + pos(rng));
    Eigen::Vector3d c = world_to_camera * w;
    if (noise_sigma > 0) c += Eigen::Vector3d(noise(rng), noise(rng), noise(rng)) * 1.0;
    in_world.push_back(w);
    in_camera.push_back(c);
  }
}

TEST(CalibrateSensor, RecoversKnownPoseExactlyWithoutNoise) {
  std::vector<Eigen::Vector3d> cam, world;
  targetPoints(0.0, cam, world);
  const SensorCalibration cal = calibrateSensor(cam, world);
  EXPECT_LT((cal.camera_in_world.translation() - trueCameraPose().translation()).norm(), 1e-9);
  EXPECT_LT(rotationDistance(cal.camera_in_world, trueCameraPose()), 1e-9);
  EXPECT_LT(cal.rms, 1e-9);
  EXPECT_LT(cal.max_residual, 1e-9);
  EXPECT_EQ(cal.points, 6);
}

TEST(CalibrateSensor, RecoversPoseWithinToleranceWithNoise) {
  const double sigma = 1e-4;
  std::vector<Eigen::Vector3d> cam, world;
  targetPoints(sigma, cam, world);
  const SensorCalibration cal = calibrateSensor(cam, world);
  EXPECT_LT((cal.camera_in_world.translation() - trueCameraPose().translation()).norm(), 1e-3);
  EXPECT_LT(rotationDistance(cal.camera_in_world, trueCameraPose()), 0.1 * kPi / 180);
  EXPECT_GT(cal.rms, 0.0);
  EXPECT_LT(cal.rms, 4 * sigma);
  EXPECT_GE(cal.max_residual, cal.rms);
}

TEST(CalibrateSensor, BadInputThrows) {
  std::vector<Eigen::Vector3d> cam, world;
  targetPoints(0.0, cam, world);
  EXPECT_THROW(calibrateSensor({cam[0], cam[1], cam[2]}, {world[0], world[1], world[2]}),
               InputError);
  EXPECT_THROW(calibrateSensor(cam, {world[0], world[1], world[2], world[3]}), InputError);
  std::vector<Eigen::Vector3d> line_cam, line_world;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Vector3d w(0.1 * i, 0.2 * i, 0.5 + 0.05 * i);
    line_world.push_back(w);
    line_cam.push_back(trueCameraPose().inverse() * w);
  }
  EXPECT_THROW(calibrateSensor(line_cam, line_world), InputError);
  std::vector<Eigen::Vector3d> nan_cam = cam;
  nan_cam[3].x() = NAN;
  EXPECT_THROW(calibrateSensor(nan_cam, world), InputError);
}

}  // namespace
}  // namespace handey
