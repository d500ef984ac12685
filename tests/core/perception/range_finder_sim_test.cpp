#include "core/perception/range_finder_sim.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::addBox;
using test::translation;

constexpr double kPi = 3.14159265358979323846;

// A small camera at height h looking straight down (optical z = -world z).
CameraModel downCamera(double h, int width = 160, int height = 120, double f = 200.0) {
  CameraModel camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = f;
  camera.cx = 0.5 * (width - 1);
  camera.cy = 0.5 * (height - 1);
  camera.min_range = 0.3;
  camera.max_range = 3.0;
  camera.pose = poseFromXyzRpy(Eigen::Vector3d(0, 0, h), Eigen::Vector3d(kPi, 0, 0));
  return camera;
}

// Table top at z = 0 (a slab 4 x 4 x 0.05 m).
Scene tableScene() {
  Scene scene;
  addBox(scene, "table", BodyRole::Obstacle, Eigen::Vector3d(4, 4, 0.05),
         translation(0, 0, -0.025));
  return scene;
}

TEST(RangeFinderSim, BoxSeenStraightDownMatchesAnalyticDepthRayByRay) {
  Scene scene = tableScene();
  const double half = 0.05, top = 0.05, h = 1.0;
  addBox(scene, "box", BodyRole::Part, Eigen::Vector3d(2 * half, 2 * half, top),
         translation(0, 0, top / 2));
  const CameraModel camera = downCamera(h);
  RangeSimOptions options;
  options.noise_sigma = 0;
  const DepthMap map = renderDepth(scene, camera, options);
  ASSERT_EQ(map.width(), camera.width);
  int on_box = 0, on_table = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      // Where the pixel-centre ray crosses the box's top plane.
      const Eigen::Vector3d p = camera.pose * camera.unproject(u, v, h - top);
      const double m = std::max(std::abs(p.x()), std::abs(p.y()));
      if (m < half - 1e-4) {
        EXPECT_NEAR(map.at(u, v), h - top, 1e-6) << u << "," << v;
        ++on_box;
      } else if (m > half + 1e-4) {
        EXPECT_NEAR(map.at(u, v), h, 1e-6) << u << "," << v;
        ++on_table;
      }
    }
  }
  EXPECT_GT(on_box, 400);
  EXPECT_GT(on_table, 10000);
}

TEST(RangeFinderSim, TiltedPlaneMatchesAnalyticDepth) {
  Scene scene;
  const Pose slab = poseFromXyzRpy(Eigen::Vector3d(0.1, -0.05, 0.2),
                                   Eigen::Vector3d(30 * kPi / 180, 10 * kPi / 180, 0.3));
  addBox(scene, "slab", BodyRole::Obstacle, Eigen::Vector3d(6, 6, 0.1), slab);
  const Eigen::Vector3d n = slab.linear().col(2);
  const double c = n.dot(slab.translation()) + 0.05;  // top face: n . x = c
  const CameraModel camera = downCamera(1.5);
  RangeSimOptions options;
  options.noise_sigma = 0;
  const DepthMap map = RangeFinderSim(scene).render(camera, options);
  const Eigen::Vector3d o = camera.pose.translation();
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d ray = camera.pose.linear() * camera.unproject(u, v, 1.0);
      const double depth = (c - n.dot(o)) / n.dot(ray);
      ASSERT_NEAR(map.at(u, v), depth, 1e-6) << u << "," << v;
    }
  }
}

TEST(RangeFinderSim, SeededNoiseIsReproducibleWithTheRequestedSigma) {
  Scene scene = tableScene();
  addBox(scene, "box", BodyRole::Part, Eigen::Vector3d(0.2, 0.2, 0.1), translation(0, 0, 0.05));
  const CameraModel camera = downCamera(1.0);
  const RangeFinderSim sim(scene);
  RangeSimOptions clean;
  clean.noise_sigma = 0;
  RangeSimOptions noisy;
  noisy.noise_sigma = 0.002;
  noisy.seed = 42;
  const DepthMap truth = sim.render(camera, clean);
  const DepthMap a = sim.render(camera, noisy);
  const DepthMap b = renderDepth(scene, camera, noisy);
  EXPECT_EQ(a.data(), b.data());  // bit for bit
  noisy.seed = 43;
  EXPECT_NE(sim.render(camera, noisy).data(), a.data());
  double sum = 0, sum2 = 0;
  int n = 0;
  for (size_t i = 0; i < truth.data().size(); ++i) {
    ASSERT_GT(truth.data()[i], 0.0f);
    const double r = a.data()[i] - truth.data()[i];
    sum += r;
    sum2 += r * r;
    ++n;
  }
  const double mean = sum / n;
  const double std_dev = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(std_dev, 0.002, 0.0002);
  EXPECT_NEAR(mean, 0.0, 0.0001);
}

TEST(RangeFinderSim, SceneNoiseSigmaIsTheDefault) {
  Scene scene = tableScene();
  scene.range_finder.noise_sigma = 0.001;
  const RangeFinderSim sim(scene);
  EXPECT_DOUBLE_EQ(sim.sceneNoiseSigma(), 0.001);
  const DepthMap noisy = sim.render(downCamera(1.0));
  int differ = 0;
  for (float d : noisy.data()) differ += std::abs(d - 1.0f) > 1e-5f ? 1 : 0;
  EXPECT_GT(differ, static_cast<int>(noisy.data().size() / 2));
}

TEST(RangeFinderSim, GrazingAnglesGiveNoReturn) {
  // A narrow field of view so every ray meets the plane at nearly the tilt angle.
  const CameraModel camera = downCamera(1.0, 64, 48, 2000.0);
  auto render = [&](double tilt_degrees, double limit_degrees) {
    Scene scene;
    addBox(
        scene, "sheet", BodyRole::Obstacle, Eigen::Vector3d(4, 4, 0.01),
        poseFromXyzRpy(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(tilt_degrees * kPi / 180, 0, 0)));
    RangeSimOptions options;
    options.noise_sigma = 0;
    options.grazing_limit = limit_degrees * kPi / 180;
    return renderDepth(scene, camera, options).validCount();
  };
  EXPECT_EQ(render(85, 80), 0);
  EXPECT_EQ(render(85, 89), 64 * 48);  // the same plane is there when the limit allows
  EXPECT_EQ(render(60, 80), 64 * 48);
}

TEST(RangeFinderSim, OutsideTheRangeWindowGivesNoReturn) {
  const Scene scene = tableScene();
  const RangeFinderSim sim(scene);
  CameraModel camera = downCamera(1.0);
  RangeSimOptions options;
  options.noise_sigma = 0;
  EXPECT_EQ(sim.render(camera, options).validCount(), camera.width * camera.height);
  camera.max_range = 0.9;
  EXPECT_EQ(sim.render(camera, options).validCount(), 0);
  camera.max_range = 3.0;
  camera.min_range = 1.3;  // the centre ray (1 m) is too close; nothing is at > 1.3 m in view
  EXPECT_EQ(sim.render(camera, options).validCount(), 0);
}

TEST(RangeFinderSim, RandomDropoutRemovesAboutThatFraction) {
  const RangeFinderSim sim(tableScene());
  RangeSimOptions options;
  options.noise_sigma = 0;
  options.dropout_probability = 0.25;
  const CameraModel camera = downCamera(1.0);
  const double kept = static_cast<double>(sim.render(camera, options).validCount()) /
                      (camera.width * camera.height);
  EXPECT_NEAR(kept, 0.75, 0.01);
}

TEST(RangeFinderSim, NonLinearityAndScaleApplyToTheRangeAlongTheRay) {
  const RangeFinderSim sim(tableScene());
  const CameraModel camera = downCamera(1.0);
  RangeSimOptions options;
  options.noise_sigma = 0;
  options.nonlinearity = 0.05;
  options.scale_error = 0.01;
  const DepthMap map = sim.render(camera, options);
  const double mid = 0.5 * (camera.min_range + camera.max_range);
  for (const auto& [u, v] : {std::pair{0, 0}, std::pair{80, 60}, std::pair{159, 17}}) {
    const Eigen::Vector3d d = camera.unproject(u, v, 1.0).normalized();
    const double range = 1.0 / d.z();  // the table is 1 m below along the axis
    const double measured = 1.01 * (range + 0.05 * (range - mid) * (range - mid));
    EXPECT_NEAR(map.at(u, v), measured * d.z(), 1e-6) << u << "," << v;
  }
}

TEST(RangeFinderSim, ClutterIsSeenUnlessExcluded) {
  Scene scene = tableScene();
  addBox(scene, "junk", BodyRole::Clutter, Eigen::Vector3d(0.1, 0.1, 0.2),
         translation(0.2, 0.1, 0.1));
  const CameraModel camera = downCamera(1.0);
  const Eigen::Vector2d pixel =
      camera.project(camera.pose.inverse() * Eigen::Vector3d(0.2, 0.1, 0.2));
  const int u = static_cast<int>(std::lround(pixel.x()));
  const int v = static_cast<int>(std::lround(pixel.y()));
  const RangeFinderSim sim(scene);
  RangeSimOptions options;
  options.noise_sigma = 0;
  EXPECT_NEAR(sim.render(camera, options).at(u, v), 0.8, 1e-6);
  options.include_clutter = false;
  EXPECT_NEAR(sim.render(camera, options).at(u, v), 1.0, 1e-6);
  options.include_clutter = true;  // the full scene is still there after the other was built
  EXPECT_NEAR(sim.render(camera, options).at(u, v), 0.8, 1e-6);
}

TEST(RangeFinderSim, Figure1WorkcellShowsPartA) {
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  const Body& a = scene.body("A");
  const double top = a.pose.translation().z() + a.geometry->bounds().max().z();
  Eigen::Vector3d centroid = a.pose * a.geometry->centerOfMass();
  centroid.z() = top;
  const CameraModel camera = CameraModel::fromRangeFinder(scene.range_finder);
  const Eigen::Vector3d in_camera = camera.pose.inverse() * centroid;
  const Eigen::Vector2d pixel = camera.project(in_camera);
  const int u = static_cast<int>(std::lround(pixel.x()));
  const int v = static_cast<int>(std::lround(pixel.y()));
  ASSERT_TRUE(u >= 0 && u < camera.width && v >= 0 && v < camera.height);
  const DepthMap map = renderDepth(scene, camera);  // the scene's noise (0.5 mm), seed 1
  EXPECT_NEAR(map.at(u, v), in_camera.z(), 0.003);
  EXPECT_GT(map.validCount(), camera.width * camera.height / 2);
}

TEST(RangeFinderSim, MeshListRendersLikeTheSceneOfThoseBodies) {
  Scene scene = tableScene();
  const Pose pose = poseFromXyzRpy(Eigen::Vector3d(0.05, 0, 0.1), Eigen::Vector3d(0.2, 0, 0.4));
  addBox(scene, "box", BodyRole::Part, Eigen::Vector3d(0.2, 0.1, 0.1), pose);
  const CameraModel camera = downCamera(1.0);
  RangeSimOptions options;
  options.noise_sigma = 0;
  const DepthMap from_scene = RangeFinderSim(scene).render(camera, options);
  std::vector<SimMesh> meshes;
  for (const Body& body : scene.bodies()) meshes.push_back({body.geometry, body.pose, false});
  const DepthMap from_meshes = RangeFinderSim(meshes).render(camera, options);
  EXPECT_EQ(from_scene.data(), from_meshes.data());
  // Only the box: the table pixels are now empty.
  const DepthMap box_only =
      RangeFinderSim({SimMesh{scene.body("box").geometry, pose, false}}).render(camera, options);
  EXPECT_GT(box_only.validCount(), 100);
  EXPECT_LT(box_only.validCount(), from_scene.validCount() / 4);
  EXPECT_THROW(RangeFinderSim({SimMesh{nullptr, pose, false}}), InputError);
}

TEST(RangeFinderSim, CroppedCameraSeesTheSolidsAsTheWholeImageDoes) {
  Scene scene = tableScene();
  addBox(scene, "a", BodyRole::Part, Eigen::Vector3d(0.1, 0.05, 0.04),
         translation(0.05, 0.02, 0.1));
  addBox(scene, "b", BodyRole::Part, Eigen::Vector3d(0.03, 0.03, 0.03),
         translation(-0.08, -0.04, 0.2));
  const std::vector<SimMesh> solids{{scene.body("a").geometry, scene.body("a").pose, false},
                                    {scene.body("b").geometry, scene.body("b").pose, false}};
  const CameraModel camera = downCamera(1.0);
  RangeSimOptions options;
  options.noise_sigma = 0;
  const RangeFinderSim sim(solids);
  const DepthMap whole = sim.render(camera, options);
  const CameraModel crop = cropToSolids(camera, solids);
  ASSERT_LT(crop.width * crop.height, camera.width * camera.height / 2);
  const DepthMap part = sim.render(crop, options);
  EXPECT_EQ(part.validCount(), whole.validCount());  // nothing of the solids is cut off
  const int u0 = static_cast<int>(std::lround(camera.cx - crop.cx));
  const int v0 = static_cast<int>(std::lround(camera.cy - crop.cy));
  for (int v = 0; v < crop.height; ++v) {
    for (int u = 0; u < crop.width; ++u) ASSERT_EQ(part.at(u, v), whole.at(u + u0, v + v0));
  }
  // Solids out of the image: a window that sees nothing.
  const CameraModel away =
      cropToSolids(camera, {{scene.body("a").geometry, translation(5, 0, 0.1), false}});
  EXPECT_EQ(sim.render(away, options).validCount(), 0);
  // A solid behind the camera: the whole image.
  EXPECT_EQ(cropToSolids(camera, {{scene.body("a").geometry, translation(0, 0, 1.5), false}}).width,
            camera.width);
}

TEST(RangeFinderSim, BadCameraOrOptionsThrowInputError) {
  const RangeFinderSim sim(tableScene());
  CameraModel camera = downCamera(1.0);
  camera.width = 0;
  EXPECT_THROW(sim.render(camera), InputError);
  camera = downCamera(1.0);
  camera.min_range = 4.0;
  EXPECT_THROW(sim.render(camera), InputError);
  RangeSimOptions options;
  options.dropout_probability = 1.5;
  EXPECT_THROW(sim.render(downCamera(1.0), options), InputError);
  options = {};
  options.grazing_limit = std::nan("");
  EXPECT_THROW(sim.render(downCamera(1.0), options), InputError);
}

}  // namespace
}  // namespace handey
