#include "bench/locate_bench.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "bench/ppf_baseline.hpp"
#include "core/collision/mesh_collision.hpp"
#include "core/common/error.hpp"
#include "core/geometry/symmetry.hpp"
#include "core/perception/localizer.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::translation;

constexpr double kPi = 3.14159265358979323846;

// A camera at height h above the origin looking straight down (optical z = -world z).
CameraModel downCamera(double h, int width = 320, int height = 240, double f = 400.0) {
  CameraModel camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = f;
  camera.cx = 0.5 * (width - 1);
  camera.cy = 0.5 * (height - 1);
  camera.min_range = 0.1;
  camera.max_range = 3.0;
  camera.pose = Pose::Identity();
  camera.pose.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).matrix();
  camera.pose.translation() = Eigen::Vector3d(0, 0, h);
  return camera;
}

PolyhedronPtr boxPtr(double x, double y, double z) {
  return std::make_shared<Polyhedron>(Polyhedron::box(Eigen::Vector3d(x, y, z)));
}

class LocateBenchGeneratorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    base_ = new Scene(loadScene(test::modelPath("scenes/figure1.scene.json")));
    parts_ = new std::vector<BenchPart>(loadBundledParts(test::modelPath("parts")));
  }
  static void TearDownTestSuite() {
    delete base_;
    delete parts_;
  }
  static Scene* base_;
  static std::vector<BenchPart>* parts_;
};
Scene* LocateBenchGeneratorTest::base_ = nullptr;
std::vector<BenchPart>* LocateBenchGeneratorTest::parts_ = nullptr;

TEST(LocateBenchPlacements, BoxHasSixRestingOnItsFaces) {
  const Polyhedron box = Polyhedron::box(Eigen::Vector3d(0.06, 0.04, 0.02));
  const auto placements = benchPlacements(box);
  ASSERT_EQ(placements.size(), 6u);
  for (const StablePlacement& p : placements) {
    // The face turned down is a face of the box; lift is half the size along it.
    const Eigen::Vector3d down = p.rotation * p.down;
    EXPECT_NEAR(down.z(), -1.0, 1e-12);
    const double half = 0.5 * std::abs(p.down.dot(Eigen::Vector3d(0.06, 0.04, 0.02)));
    EXPECT_NEAR(p.lift, half, 1e-12);
  }
}

TEST(LocateBenchPlacements, ASideThatTipsOverIsNotStable) {
  // A prism on an obtuse triangle: the centre of mass, (0.07, 0.0033), does not project onto
  // the short side from (0.1, 0) to (0.11, 0.01), so that side cannot hold it; the caps and the
  // two long sides can.
  const std::vector<Eigen::Vector2d> triangle = {{0.0, 0.0}, {0.1, 0.0}, {0.11, 0.01}};
  const Polyhedron prism = Polyhedron::extrudedPolygon(triangle, 0.02);
  const auto placements = benchPlacements(prism);
  EXPECT_EQ(placements.size(), 4u);
  const Eigen::Vector3d short_side_normal = Eigen::Vector3d(1, -1, 0).normalized();
  for (const StablePlacement& p : placements) {
    EXPECT_GT((p.down - short_side_normal).norm(), 1e-6);
  }
}

TEST(LocateBenchOcclusion, PlankOverHalfABoxTopHidesHalf) {
  const CameraModel camera = downCamera(1.0);
  const SimMesh part{boxPtr(0.1, 0.1, 0.05), translation(0, 0, 0.025), false};
  const SimMesh table{boxPtr(1.0, 1.0, 0.05), translation(0, 0, -0.025), false};
  // A plank 0.2 m long resting on the top, its edge on the box's centre line x = 0.
  const SimMesh plank{boxPtr(0.2, 0.3, 0.01), translation(0.1, 0, 0.0555), true};
  const OcclusionMeasure half = measureOcclusion(camera, part, {table, plank});
  EXPECT_GT(half.pixels_alone, 1000);
  EXPECT_NEAR(half.occlusion, 0.5, 0.02);
  const OcclusionMeasure none = measureOcclusion(camera, part, {table});
  EXPECT_EQ(none.pixels_visible, none.pixels_alone);
  EXPECT_EQ(none.occlusion, 0.0);
  const SimMesh cover{boxPtr(0.3, 0.3, 0.01), translation(0, 0, 0.0555), true};
  EXPECT_NEAR(measureOcclusion(camera, part, {table, cover}).occlusion, 1.0, 1e-12);
  // A non-clutter mesh in front hides the part in both counts: nothing more is "occluded".
  const SimMesh shelf{boxPtr(0.2, 0.3, 0.01), translation(0.1, 0, 0.0555), false};
  const OcclusionMeasure fixed = measureOcclusion(camera, part, {table, shelf});
  EXPECT_EQ(fixed.pixels_alone, half.pixels_visible);
  EXPECT_EQ(fixed.occlusion, 0.0);
}

TEST_F(LocateBenchGeneratorTest, DeterministicForASeed) {
  const LocateBenchGenerator a(*base_, *parts_), b(*base_, *parts_);
  BenchGeneratorOptions other;
  other.seed = 2;
  const LocateBenchGenerator c(*base_, *parts_, other);
  const auto batch = a.generate(0, 4);
  for (int i = 0; i < 4; ++i) {
    const BenchScene again = b.generate(i);
    EXPECT_TRUE(batch[i].truth.isApprox(again.truth, 0.0)) << i;
    EXPECT_EQ(batch[i].noise_sigma, again.noise_sigma);
    EXPECT_EQ(batch[i].render_seed, again.render_seed);
    EXPECT_EQ(batch[i].occlusion.pixels_visible, again.occlusion.pixels_visible);
    ASSERT_EQ(batch[i].clutter.size(), again.clutter.size());
    for (size_t k = 0; k < again.clutter.size(); ++k) {
      EXPECT_TRUE(batch[i].clutter[k].pose.isApprox(again.clutter[k].pose, 0.0));
      EXPECT_EQ(batch[i].clutter[k].size, again.clutter[k].size);
    }
    EXPECT_FALSE(batch[i].truth.isApprox(c.generate(i).truth, 1e-6)) << i;
  }
  // The same depth map, noise included.
  EXPECT_EQ(a.render(batch[1]).data(), b.render(b.generate(1)).data());
}

TEST_F(LocateBenchGeneratorTest, PartRestsOnTheTableInsideTheVArea) {
  const LocateBenchGenerator generator(*base_, *parts_);
  EXPECT_EQ(generator.tableHeight(), 0.0);
  for (const BenchScene& s : generator.generate(0, 12)) {
    const Polyhedron& model = *generator.parts()[s.part].model;
    double z_min = 1e9;
    for (const Eigen::Vector3d& v : model.vertices()) {
      const Eigen::Vector3d w = s.truth * v;
      z_min = std::min(z_min, w.z());
      EXPECT_TRUE(generator.vArea().contains(w)) << s.part_name << " vertex " << w.transpose();
    }
    EXPECT_NEAR(z_min, generator.tableHeight(), 1e-6) << s.index << " " << s.part_name;
    EXPECT_GE(s.noise_sigma, 0.0005);
    EXPECT_LE(s.noise_sigma, 0.002);
    // Stable: the centre of mass is above the support (inside the hull of the lowest points).
    const Eigen::Vector3d up = s.truth.linear().transpose() * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(up.dot(generator.placements(s.part)[s.placement].down), -1.0, 1e-9);
  }
}

TEST_F(LocateBenchGeneratorTest, ClutterDoesNotIntersectThePart) {
  const LocateBenchGenerator generator(*base_, *parts_);
  int over = 0;
  for (const BenchScene& s : generator.generate(0, 12)) {
    const Polyhedron& model = *generator.parts()[s.part].model;
    EXPECT_FALSE(s.clutter.empty());
    for (const BenchClutter& c : s.clutter) {
      EXPECT_FALSE(meshesCollide(model, s.truth, *c.geometry, c.pose))
          << "scene " << s.index << " " << toString(c.place) << " " << toString(c.kind);
      over += c.place == BenchClutter::Place::Over ? 1 : 0;
    }
  }
  EXPECT_GT(over, 0);  // some scenes have a plank or a bar across the part
}

TEST_F(LocateBenchGeneratorTest, OcclusionBandsAreAllWellRepresented) {
  const LocateBenchGenerator generator(*base_, *parts_);
  int per_band[kOcclusionBands] = {0, 0, 0};
  for (const BenchScene& s : generator.generate(0, 60)) {
    EXPECT_LE(s.occlusion.occlusion, 0.6) << s.index;
    EXPECT_GT(s.occlusion.pixels_alone, 0) << s.index;
    ++per_band[occlusionBand(s.occlusion.occlusion)];
  }
  for (int b = 0; b < kOcclusionBands; ++b) {
    EXPECT_GE(per_band[b], 15) << "band " << occlusionBandName(b);
  }
}

TEST(LocateBenchPpf, FindsABoxInANoiseFreeScene) {
  const PolyhedronPtr box = boxPtr(0.06, 0.04, 0.03);
  PpfOptions options;
  options.relative_sampling_step = 0.07;
  options.relative_distance_step = 0.07;
  options.model_samples = 5000;
  const auto start = std::chrono::steady_clock::now();
  PpfBaseline ppf(box, options);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (seconds > 20.0) GTEST_SKIP() << "PPF training took " << seconds << " s; skipping";
  EXPECT_GT(ppf.modelPoints(), 50);

  // Seen obliquely, so that the top and two sides show (a lone plane fixes no pose).
  CameraModel camera = downCamera(0.8, 320, 240, 400.0);
  const Eigen::Vector3d eye(0.35, 0.25, 0.6), target(0.03, -0.02, 0.0);
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  camera.pose.linear() << x, z.cross(x), z;
  camera.pose.translation() = eye;
  Pose truth = Pose::Identity();
  truth.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).matrix();
  truth.translation() = Eigen::Vector3d(0.03, -0.02, 0.015);
  const SimMesh table{boxPtr(0.6, 0.6, 0.05), translation(0, 0, -0.025), false};
  RangeSimOptions sim;
  sim.noise_sigma = 0.0;
  const DepthMap map = RangeFinderSim({table, SimMesh{box, truth, false}}).render(camera, sim);
  SearchRegion region;
  region.min = Eigen::Vector3d(-0.2, -0.2, 0.0);
  region.max = Eigen::Vector3d(0.2, 0.2, 0.2);
  const PpfResult result = ppf.locate(map, &region);
  ASSERT_TRUE(result.found) << result.reason;
  // Coarse training (7 % of the diameter, 24-degree angle bins in OpenCV's voting) gives a
  // coarse pose: found means within 15 mm and 10 degrees here (the benchmark trains finer).
  const PoseError error =
      symmetricPoseError(truth, result.model_in_world, symmetryTransforms(*box));
  EXPECT_LT(error.translation, 0.015);
  EXPECT_LT(error.rotation, 10.0 * kPi / 180.0);
  // Not found where the region holds too few points.
  SearchRegion empty;
  empty.min = Eigen::Vector3d(1.0, 1.0, 1.0);
  empty.max = Eigen::Vector3d(1.1, 1.1, 1.1);
  EXPECT_FALSE(ppf.locate(map, &empty).found);
}

// The check that tells a wrong pose the map cannot distinguish from the truth.
TEST(LocateBenchViewDifference, CountsPixelsBeyondAOnePixelShift) {
  CameraModel camera;
  camera.width = 40;
  camera.height = 30;
  camera.fx = camera.fy = 50.0;
  camera.cx = 19.5;
  camera.cy = 14.5;
  DepthMap a(camera);
  for (float& z : a.data()) z = 1.0f;
  // A 6 x 4 block 5 cm nearer.
  auto block = [&](int u0, int v0) {
    DepthMap m = a;
    for (int v = v0; v < v0 + 4; ++v)
      for (int u = u0; u < u0 + 6; ++u) m.data()[v * camera.width + u] = 0.95f;
    return m;
  };
  const DepthMap b = block(10, 10);
  EXPECT_EQ(viewDifference(b, b), 0);
  EXPECT_EQ(viewDifference(b, block(11, 10)), 0) << "one pixel of shift is tolerated";
  EXPECT_EQ(viewDifference(b, block(11, 10), 0), 8) << "without the shift, a column each side";
  // Three pixels of shift: two columns of the block (8) and, where the other block now is,
  // the 2 x 2 of background whose neighbours are all block (4).
  EXPECT_EQ(viewDifference(b, block(13, 10)), 12);
  EXPECT_EQ(viewDifference(a, b), 24);  // the whole block has no match in a
  // Depth within the tolerance agrees; a missing return agrees only with a missing return.
  DepthMap c = b;
  c.data()[0] = 1.002f;
  EXPECT_EQ(viewDifference(b, c), 0);
  c.data()[0] = 0.0f;
  c.data()[1] = 0.0f;
  c.data()[camera.width] = 0.0f;
  c.data()[camera.width + 1] = 0.0f;
  EXPECT_EQ(viewDifference(b, c), 4);  // the 2 x 2 without return has no match in b
  CameraModel other = camera;
  other.width = 20;
  EXPECT_THROW(viewDifference(b, DepthMap(other)), InputError);
}

TEST(LocateBenchCli, PrintsJsonWithTheKeys) {
  const test::CliResult r =
      test::runCli("bench locate --scene " + test::modelPath("scenes/figure1.scene.json") +
                   " --count 3 --ppf-count 0 --seed 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("scenes"), 3);
  for (const char* key : {"success_rate", "by_band", "median_ms", "p90_ms",
                          "indistinguishable_failures", "success_or_indistinguishable_rate"}) {
    EXPECT_TRUE(j.at("ours").contains(key)) << key;
    EXPECT_TRUE(j.at("ppf").contains(key)) << key;
  }
  EXPECT_TRUE(j.at("ppf").contains("training_s"));
  EXPECT_EQ(j.at("ours").at("by_band").size(), 3u);
  EXPECT_EQ(j.at("ours").at("scenes"), 3);
  EXPECT_EQ(j.at("ppf").at("scenes"), 0);
  EXPECT_TRUE(j.contains("targets"));
  ASSERT_EQ(j.at("per_scene").size(), 3u);
  EXPECT_TRUE(j.at("per_scene")[0].contains("occlusion"));
  EXPECT_NE(r.err.find("band"), std::string::npos);  // the table on stderr

  EXPECT_EQ(test::runCli("bench locate --scene " + test::modelPath("scenes/figure1.scene.json") +
                         " --count -1")
                .exit_code,
            2);
  EXPECT_EQ(test::runCli("bench locate --scene /nonexistent.scene.json --count 1").exit_code, 2);
}

// Seed 1, scenes 4 and 5: part B on its side, its groove away from the range finder; the first
// map leaves the half turn open (scene 5 answers it), a second look settles both.
TEST(LocateBenchCli, SecondLooksSettleWhatTheFirstMapLeftOpen) {
  const std::string command = "bench locate --scene " +
                              test::modelPath("scenes/figure1.scene.json") +
                              " --count 6 --ppf-count 0 --seed 1";
  const test::CliResult r = test::runCli(command);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.contains("second_look"));
  EXPECT_EQ(j.at("second_look").at("enabled"), true);
  EXPECT_GE(j.at("second_look").at("scenes_looked_at").get<int>(), 2);
  const nlohmann::json& with = j.at("second_look").at("with_second_look");
  EXPECT_GE(with.at("successes").get<int>(), j.at("ours").at("successes").get<int>() + 1);
  for (int index : {4, 5}) {
    const nlohmann::json& scene = j.at("per_scene")[index];
    ASSERT_EQ(scene.at("part"), "part_b");
    ASSERT_TRUE(scene.contains("second_look")) << index;
    const nlohmann::json& look = scene.at("second_look");
    EXPECT_GE(look.at("looks").get<int>(), 1) << index;
    EXPECT_EQ(look.at("turns").size(), look.at("looks").get<size_t>());
    EXPECT_EQ(look.at("settled"), true) << index;
    EXPECT_EQ(look.at("success"), true) << index;
  }
  EXPECT_EQ(j.at("per_scene")[5].at("ours").at("success"), false);  // the first map alone
  EXPECT_TRUE(j.at("targets").contains("measured_with_second_look"));
  EXPECT_NE(r.err.find("second look"), std::string::npos);

  const test::CliResult off = test::runCli(command + " --no-second-look");
  ASSERT_EQ(off.exit_code, 0) << off.err;
  const nlohmann::json k = nlohmann::json::parse(off.out);
  EXPECT_EQ(k.at("second_look").at("enabled"), false);
  EXPECT_EQ(k.at("second_look").at("scenes_looked_at"), 0);
  EXPECT_FALSE(k.at("per_scene")[5].contains("second_look"));
  // The first map's figures do not depend on the looks.
  EXPECT_EQ(k.at("ours").at("successes"), j.at("ours").at("successes"));
}

// Two generated scenes where the L-bracket was once "found" standing inside a clutter box,
// its low flange hidden in the box yet not counted as hidden because it is near the table:
// near-table pixels that something nearer covers must count as occluded.
TEST_F(LocateBenchGeneratorTest, APoseWithItsLowPartsUnderClutterDoesNotWin) {
  const LocateBenchGenerator generator(*base_, *parts_);
  for (int index : {8, 187}) {
    const BenchScene s = generator.generate(index);
    ASSERT_EQ(s.part_name, "l_bracket") << index;
    const DepthMap map = generator.render(s);
    const Localizer localizer(parts_->at(static_cast<size_t>(s.part)).model);
    LocateOptions options;
    options.use_region = true;
    options.resting_on_support = true;
    options.region.min = generator.vArea().min;
    options.region.max = generator.vArea().max;
    options.noise_sigma = s.noise_sigma;
    const LocateReport report = localizer.locate(map, options);
    ASSERT_TRUE(report.found) << index << ": " << report.stage.reason;
    const PoseError error =
        symmetricPoseError(s.truth, report.best.model_in_world, localizer.symmetries());
    EXPECT_LT(error.translation, 0.005) << index;
    EXPECT_LT(error.rotation, 3.0 * kPi / 180.0) << index;
  }
}

// Generated scenes (seed 1) that the localizer once got wrong. 37 and 169: a half-turn twin
// of part A and of the L-bracket scored above the truth because more of the truth lies under
// an occluder (the score is a fraction of the pixels a pose predicts); of two poses over the
// same pixels, the one that explains more of them must win. 70: the hexagonal prism's yaw was
// left 7 degrees off where only its outline tells the yaw.
TEST_F(LocateBenchGeneratorTest, TwinsAndYawsThatTheOutlineDecides) {
  const LocateBenchGenerator generator(*base_, *parts_);
  for (int index : {37, 169, 70}) {
    const BenchScene s = generator.generate(index);
    const DepthMap map = generator.render(s);
    const Localizer localizer(parts_->at(static_cast<size_t>(s.part)).model);
    LocateOptions options;
    options.use_region = true;
    options.resting_on_support = true;
    options.region.min = generator.vArea().min;
    options.region.max = generator.vArea().max;
    options.noise_sigma = s.noise_sigma;
    const LocateReport report = localizer.locate(map, options);
    ASSERT_TRUE(report.found) << index << ": " << report.stage.reason;
    const PoseError error =
        symmetricPoseError(s.truth, report.best.model_in_world, localizer.symmetries());
    EXPECT_LT(error.translation, 0.005) << index << " " << s.part_name;
    EXPECT_LT(error.rotation, 3.0 * kPi / 180.0) << index << " " << s.part_name;
  }
}

// Scene 61 (seed 1): the L-bracket, a third hidden, and its half-turn twin explain the map
// equally well (their noise-free maps differ in 2 pixels beyond a one-pixel shift), though the
// twin's score is more than the ambiguity margin above: whichever wins, the other pose is
// reported as an alternative.
TEST_F(LocateBenchGeneratorTest, IndistinguishableTwinIsReportedAsAnAlternative) {
  const LocateBenchGenerator generator(*base_, *parts_);
  const BenchScene s = generator.generate(61);
  ASSERT_EQ(s.part_name, "l_bracket");
  const Localizer localizer(parts_->at(static_cast<size_t>(s.part)).model);
  LocateOptions options;
  options.use_region = true;
  options.resting_on_support = true;
  options.region.min = generator.vArea().min;
  options.region.max = generator.vArea().max;
  options.noise_sigma = s.noise_sigma;
  const LocateReport report = localizer.locate(generator.render(s), options);
  ASSERT_TRUE(report.found) << report.stage.reason;
  auto near = [&](const PoseHypothesis& h) {
    const PoseError e = symmetricPoseError(s.truth, h.model_in_world, localizer.symmetries());
    return e.translation < 0.005 && e.rotation < 3.0 * kPi / 180.0;
  };
  bool truth_reported = near(report.best), twin_reported = !near(report.best);
  for (const PoseHypothesis& alt : report.alternatives) {
    truth_reported = truth_reported || near(alt);
    const PoseError e = symmetricPoseError(s.truth, alt.model_in_world, localizer.symmetries());
    twin_reported = twin_reported || e.rotation > 170.0 * kPi / 180.0;
  }
  EXPECT_TRUE(truth_reported);
  EXPECT_TRUE(twin_reported);
}

// Seed-1 scenes 14 and 68: the T-block tipped onto a slanted face, half hidden, with one edge
// segment on it (an inclined edge, both ends hidden) and none of its horizontal edges seen:
// the segment's slope, heading and heights above the table fix the pose.
TEST_F(LocateBenchGeneratorTest, ATippedPartSeenByOneInclinedEdgeIsFound) {
  const LocateBenchGenerator generator(*base_, *parts_);
  for (int index : {14, 68}) {
    const BenchScene s = generator.generate(index);
    ASSERT_EQ(s.part_name, "t_block") << index;
    const Localizer localizer(parts_->at(static_cast<size_t>(s.part)).model);
    LocateOptions options;
    options.use_region = true;
    options.resting_on_support = true;
    options.region.min = generator.vArea().min;
    options.region.max = generator.vArea().max;
    options.noise_sigma = s.noise_sigma;
    const LocateReport report = localizer.locate(generator.render(s), options);
    ASSERT_TRUE(report.found) << index << ": " << report.stage.reason;
    const PoseError error =
        symmetricPoseError(s.truth, report.best.model_in_world, localizer.symmetries());
    EXPECT_LT(error.translation, 0.005) << index;
    EXPECT_LT(error.rotation, 3.0 * kPi / 180.0) << index;
  }
}

}  // namespace
}  // namespace handey
