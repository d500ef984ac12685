// What a map says about itself: the noise estimated from its planar patches follows the noise
// it was rendered with (0.5 to 3 mm, several seeds), and the table check finds the table where
// the scene has it in a calibrated map and names the discrepancy of a depth-scale error or a
// lowered camera, warning at a few millimetres and refusing beyond a centimetre.

#include "core/perception/map_quality.hpp"

#include <gtest/gtest.h>

#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

DepthMap render(const Scene& scene, double sigma, std::uint64_t seed, double scale_error = 0.0) {
  RangeSimOptions sim;
  sim.noise_sigma = sigma;
  sim.seed = seed;
  sim.scale_error = scale_error;
  return renderDepth(scene, CameraModel::fromRangeFinder(scene.range_finder), sim);
}

TEST(MapQuality, TheNoiseEstimateFollowsTheRenderedNoise) {
  const Scene scene = figure1();
  for (const double sigma : {0.0005, 0.001, 0.002, 0.003}) {
    for (const std::uint64_t seed : {11u, 12u, 13u}) {
      const NoiseEstimate e = estimateDepthNoise(render(scene, sigma, seed));
      ASSERT_TRUE(e.ok) << e.note;
      EXPECT_NEAR(e.sigma, sigma, 0.2 * sigma) << "sigma " << sigma << " seed " << seed;
      EXPECT_GT(e.patches, 100);
    }
  }
}

TEST(MapQuality, ACalibratedMapShowsTheTableWhereTheSceneHasIt) {
  const Scene scene = figure1();
  const TableCheck ok = checkTable(render(scene, 0.001, 3), scene);
  ASSERT_TRUE(ok.seen);
  EXPECT_LT(std::abs(ok.offset), 0.001);
  EXPECT_LT(ok.tilt, 0.002);
  EXPECT_FALSE(ok.warn);
  EXPECT_TRUE(ok.message.empty());
}

TEST(MapQuality, ADepthScaleErrorOrAMovedCameraIsNamed) {
  const Scene scene = figure1();
  // 0.5 % too long: the table about 5 mm low (the camera is 1.1 m above it): a warning.
  const TableCheck small = checkTable(render(scene, 0.001, 3, 0.005), scene);
  ASSERT_TRUE(small.seen);
  EXPECT_TRUE(small.warn);
  EXPECT_FALSE(small.refuse);
  EXPECT_LT(small.offset, -0.003);
  EXPECT_NE(small.message.find("below"), std::string::npos) << small.message;
  // 2 %: about 2 cm, refused.
  const TableCheck large = checkTable(render(scene, 0.001, 3, 0.02), scene);
  ASSERT_TRUE(large.seen);
  EXPECT_TRUE(large.refuse);
  EXPECT_NEAR(large.offset, -0.02 * 1.1, 0.006);
  // The camera believed 15 mm higher than it is: the table seen 15 mm too high.
  Scene moved = scene;
  DepthMap shifted = render(scene, 0.001, 3);
  Pose believed = shifted.camera().pose;
  believed.translation().z() += 0.015;
  shifted.setCameraPose(believed);
  const TableCheck up = checkTable(shifted, moved);
  ASSERT_TRUE(up.seen);
  EXPECT_NEAR(up.offset, 0.015, 0.001);
  EXPECT_TRUE(up.refuse);
  EXPECT_NE(up.message.find("above"), std::string::npos) << up.message;
}

}  // namespace
}  // namespace handey
