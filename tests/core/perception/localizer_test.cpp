#include "core/perception/localizer.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <memory>
#include <random>
#include <string>

#include "bench/locate_bench.hpp"
#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/geometry/symmetry.hpp"
#include "core/perception/depth_io.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

LocateOptions optionsFor(const Scene& scene, double noise) {
  LocateOptions options;
  options.noise_sigma = std::max(noise, 5e-4);
  options.use_region = true;
  options.region = {scene.v_area.min, scene.v_area.max};
  return options;
}

// Figure 1 without its clutter and part A, with a bundled part `name` (parts/<name>.stl)
// placed at `pose` instead.
Scene figure1WithOnly(const std::string& name, const Pose& pose) {
  Scene scene = figure1();
  for (const char* c : {"clutter_1", "clutter_2", "clutter_3"}) scene.removeBody(c);
  scene.removeBody("A");
  Body part;
  part.name = name;
  part.role = BodyRole::Part;
  part.shape.kind = Shape::Kind::Mesh;
  part.shape.mesh = test::modelPath("parts/" + name + ".stl");
  part.pose = pose;
  scene.addBody(part);
  return scene;
}

DepthMap render(const Scene& scene, double noise, uint64_t seed) {
  RangeSimOptions sim;
  sim.noise_sigma = noise;
  sim.seed = seed;
  return renderDepth(scene, CameraModel::fromRangeFinder(scene.range_finder), sim);
}

Pose yawPose(double x, double y, double yaw) {
  Pose pose = Pose::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(x, y, 0.0);
  return pose;
}

void addClutterBox(Scene& scene, const std::string& name, const Eigen::Vector3d& size,
                   const Pose& pose) {
  Body body;
  body.name = name;
  body.role = BodyRole::Clutter;
  body.shape.kind = Shape::Kind::Box;
  body.shape.box = size;
  body.pose = pose;
  scene.addBody(body);
}

// Fraction of A's pixels hidden by clutter: A's pixels with and without the clutter.
double occlusionOfA(const Scene& scene) {
  const CameraModel camera = CameraModel::fromRangeFinder(scene.range_finder);
  RangeSimOptions sim;
  sim.noise_sigma = 0.0;
  Scene without_a = scene;
  without_a.removeBody("A");
  const DepthMap with = renderDepth(scene, camera, sim);
  const DepthMap without = renderDepth(without_a, camera, sim);
  sim.include_clutter = false;
  const DepthMap no_clutter = renderDepth(scene, camera, sim);
  Scene bare = without_a;
  const DepthMap bare_map = renderDepth(bare, camera, sim);
  int a_pixels = 0, a_visible = 0;
  for (size_t k = 0; k < with.data().size(); ++k) {
    if (std::abs(no_clutter.data()[k] - bare_map.data()[k]) > 1e-6) ++a_pixels;
    if (std::abs(with.data()[k] - without.data()[k]) > 1e-6) ++a_visible;
  }
  return a_pixels == 0 ? 1.0 : 1.0 - static_cast<double>(a_visible) / a_pixels;
}

void expectLocated(const Localizer& localizer, const DepthMap& map, const LocateOptions& options,
                   const Pose& truth, const std::string& what) {
  const LocateReport report = localizer.locate(map, options);
  ASSERT_TRUE(report.found) << what << ": " << report.stage.reason << " (best score "
                            << report.best_score_seen << ", " << report.segments.size()
                            << " segments, " << report.hypotheses_verified << " verified)";
  const PoseError err =
      symmetricPoseError(truth, report.best.model_in_world, localizer.symmetries());
  EXPECT_LT(err.translation, 0.005) << what;
  EXPECT_LT(err.rotation, 3.0 * kDeg) << what;
  EXPECT_GE(report.best.score, options.min_score) << what;
  EXPECT_FALSE(report.best.matches.empty()) << what;
}

// The segments an ideal edge detector would give: A's model edges with a face towards the
// sensor, shortened a little as occlusion and pixel sampling do.
std::vector<Segment3> idealSegments(const Polyhedron& model, const Pose& model_in_camera) {
  std::vector<Segment3> out;
  for (const Edge& e : model.edges()) {
    const Eigen::Vector3d a = model_in_camera * e.p0, b = model_in_camera * e.p1;
    const Eigen::Vector3d view = (0.5 * (a + b)).normalized();
    const bool fa = (model_in_camera.linear() * model.faces()[e.face_a].normal).dot(view) < -0.17;
    const bool fb = (model_in_camera.linear() * model.faces()[e.face_b].normal).dot(view) < -0.17;
    if (!fa && !fb) continue;
    Segment3 s;
    s.p0 = a + 0.1 * (b - a);
    s.p1 = b - 0.1 * (b - a);
    s.kind = (fa && fb) ? EdgeKind::Crease : EdgeKind::Jump;
    if (s.length() > 0.01) out.push_back(s);
  }
  return out;
}

TEST(Localizer, IdealSegmentsGiveTheExactPose) {
  Scene scene = figure1();
  for (const char* c : {"clutter_1", "clutter_2", "clutter_3"}) scene.removeBody(c);
  const Localizer localizer(scene.body("A").geometry);
  const DepthMap map = render(scene, 0.0, 1);
  const Pose truth = scene.body("A").pose;
  const Pose in_camera = map.camera().pose.inverse() * truth;
  const LocateReport report =
      localizer.locate(map, idealSegments(localizer.model(), in_camera), optionsFor(scene, 0.0));
  ASSERT_TRUE(report.found) << report.stage.reason << " " << report.hypotheses_generated;
  const PoseError err =
      symmetricPoseError(truth, report.best.model_in_world, localizer.symmetries());
  EXPECT_LT(err.translation, 0.001);
  EXPECT_LT(err.rotation, 0.5 * kDeg);
  EXPECT_GT(report.best.score, 0.9);
}

TEST(Localizer, FindsPartAInTheFigure1Workcell) {
  const Scene scene = figure1();
  const Localizer localizer(scene.body("A").geometry);
  const DepthMap map = render(scene, scene.range_finder.noise_sigma, 1);
  expectLocated(localizer, map, optionsFor(scene, scene.range_finder.noise_sigma),
                scene.body("A").pose, "figure 1");
}

// The hypotheses are verified and refined on the task pool: one thread gives the same answer,
// bit for bit, and so do calls that reuse a thread's buffers for maps of other sizes.
TEST(Localizer, TheAnswerDoesNotDependOnTheThreads) {
  const Scene scene = figure1();
  const Localizer localizer(scene.body("A").geometry);
  const DepthMap map = render(scene, scene.range_finder.noise_sigma, 3);
  LocateOptions options = optionsFor(scene, scene.range_finder.noise_sigma);
  options.resting_on_support = true;
  auto expectSame = [](const LocateReport& a, const LocateReport& b) {
    ASSERT_EQ(a.found, b.found);
    EXPECT_EQ(a.hypotheses_generated, b.hypotheses_generated);
    EXPECT_EQ(a.hypotheses_verified, b.hypotheses_verified);
    EXPECT_EQ(a.best_score_seen, b.best_score_seen);
    EXPECT_EQ(a.best.score, b.best.score);
    EXPECT_EQ(a.best.predicted, b.best.predicted);
    EXPECT_EQ(a.best.explained, b.best.explained);
    EXPECT_TRUE(a.best.model_in_camera.matrix() == b.best.model_in_camera.matrix());
    ASSERT_EQ(a.alternatives.size(), b.alternatives.size());
    for (size_t k = 0; k < a.alternatives.size(); ++k) {
      EXPECT_TRUE(a.alternatives[k].model_in_camera.matrix() ==
                  b.alternatives[k].model_in_camera.matrix());
    }
  };
  const LocateReport pooled = localizer.locate(map, options);
  ASSERT_TRUE(pooled.found) << pooled.stage.reason;
  LocateReport single;
  {
    const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
    single = localizer.locate(map, options);
  }
  expectSame(pooled, single);
  // A smaller map first (another camera): the buffers kept for the next map are resized.
  CameraModel small = map.camera();
  small.width = 320;
  small.height = 240;
  DepthMap other(small);
  for (int v = 0; v < small.height; ++v) {
    for (int u = 0; u < small.width; ++u) other.at(u, v) = map.at(u + 160, v + 120);
  }
  localizer.locate(other, options);
  expectSame(pooled, localizer.locate(map, options));
}

TEST(Localizer, SeededPosesInTheVAreaWithNoise) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ux(0.42, 0.64), uy(-0.17, 0.17), uyaw(-3.1, 3.1);
  for (int k = 0; k < 6; ++k) {
    Scene scene = figure1();
    for (const char* c : {"clutter_1", "clutter_2", "clutter_3"}) scene.removeBody(c);
    const Pose truth = yawPose(ux(rng), uy(rng), uyaw(rng));
    scene.setPose("A", truth);
    const double noise = 0.0005 + 0.0015 * (k / 5.0);
    const Localizer localizer(scene.body("A").geometry);
    expectLocated(localizer, render(scene, noise, 100 + k), optionsFor(scene, noise), truth,
                  "seeded scene " + std::to_string(k));
  }
}

TEST(Localizer, PartlyHiddenByAPlankAbove) {
  // A plank floating over A hides part of it: the localizer must still find it.
  Scene scene = figure1();
  const Pose truth = scene.body("A").pose;
  const Eigen::Vector3d com = truth * scene.body("A").geometry->centerOfMass();
  for (int k = 0; k < 3; ++k) {
    Scene s = scene;
    Pose plank = yawPose(com.x() + 0.045 - 0.008 * k, com.y(), 0.3);
    plank.translation().z() = 0.15;
    addClutterBox(s, "plank", {0.05, 0.3, 0.01}, plank);
    const double hidden = occlusionOfA(s);
    EXPECT_GT(hidden, 0.05 + 0.1 * k) << "the plank must hide part of A";
    const Localizer localizer(s.body("A").geometry);
    expectLocated(
        localizer, render(s, 0.001, 3 + k), optionsFor(s, 0.001), truth,
        "plank " + std::to_string(k) + " (" + std::to_string(100 * hidden) + " % hidden)");
  }
}

TEST(Localizer, SymmetricPartReportsEquivalentPoses) {
  const Scene scene = figure1WithOnly("hex_prism", yawPose(0.52, 0.05, 0.2));
  const Localizer localizer(scene.body("hex_prism").geometry);
  ASSERT_EQ(localizer.symmetries().size(), 12u);
  const DepthMap map = render(scene, 0.001, 5);
  const LocateReport report = localizer.locate(map, optionsFor(scene, 0.001));
  ASSERT_TRUE(report.found) << report.stage.reason;
  EXPECT_EQ(report.equivalent.size(), 11u);
  for (const PoseHypothesis& h : report.equivalent) {
    // Every equivalent pose is a different pose of the frame, but the same solid in space.
    const PoseError plain = symmetricPoseError(scene.body("hex_prism").pose, h.model_in_world, {});
    const PoseError sym =
        symmetricPoseError(scene.body("hex_prism").pose, h.model_in_world, localizer.symmetries());
    EXPECT_GT(plain.rotation + plain.translation, 1e-3);
    EXPECT_LT(sym.translation, 0.005);
    EXPECT_LT(sym.rotation, 3.0 * kDeg);
  }
}

// A wedge on the table, partly hidden by a plank above, its back face flush against the side
// of a taller box; elsewhere a box of the wedge's footprint. The wedge turned upside down onto
// that box, its bottom flush with the box's top and the rest inside, explains the box as well
// as the truth explains what is seen of the wedge: but it floats on the box in none of the
// wedge's stable placements, and the truth must win (the box it touches must not cost it).
TEST(Localizer, WedgeFlushAgainstABoxIsFoundAtItsPose) {
  const double yaw = 0.4;
  Scene scene = figure1WithOnly("wedge", yawPose(0.50, -0.05, yaw));
  const Body wedge = scene.body("wedge");  // a copy: the clutter added below may move bodies
  // The wedge's back face is its x = -0.03 plane, 3 cm tall; the box stands against it.
  const Eigen::Matrix3d turn = wedge.pose.linear();
  Pose beside = wedge.pose;
  beside.translation() += turn * Eigen::Vector3d(-0.03 - 0.025, 0.0, 0.0225);
  addClutterBox(scene, "beside", {0.05, 0.07, 0.045}, beside);
  Pose same_size = yawPose(0.60, 0.10, -0.7);
  same_size.translation().z() = 0.018;
  addClutterBox(scene, "same_size", {0.06, 0.04, 0.036}, same_size);
  Pose plank = yawPose(0.50 + 0.02 * std::cos(yaw), -0.05 + 0.02 * std::sin(yaw), yaw + 1.2);
  plank.translation().z() = 0.12;
  addClutterBox(scene, "plank", {0.3, 0.03, 0.012}, plank);
  const Localizer localizer(scene.body("wedge").geometry);
  for (int k = 0; k < 3; ++k) {
    const double noise = 0.001 + 0.0005 * k;
    LocateOptions options = optionsFor(scene, noise);
    options.resting_on_support = true;
    const LocateReport report = localizer.locate(render(scene, noise, 20 + k), options);
    ASSERT_TRUE(report.found) << noise << ": " << report.stage.reason;
    const PoseError err =
        symmetricPoseError(wedge.pose, report.best.model_in_world, localizer.symmetries());
    EXPECT_LT(err.translation, 0.005) << noise;
    EXPECT_LT(err.rotation, 3.0 * kDeg) << noise;
  }
}

// The part of each of the benchmark's generated scenes `indices` (of `seed`) is found at its
// true pose, as `bench locate` runs the localizer on them.
void expectGeneratedScenesLocated(uint64_t seed, const std::vector<int>& indices) {
  const std::vector<BenchPart> parts = loadBundledParts(test::modelPath("parts"));
  BenchGeneratorOptions generator_options;
  generator_options.seed = seed;
  const LocateBenchGenerator generator(figure1(), parts, generator_options);
  for (int index : indices) {
    const BenchScene s = generator.generate(index);
    const Localizer localizer(parts[static_cast<size_t>(s.part)].model);
    expectLocated(localizer, generator.render(s), generator.locateOptions(s), s.truth,
                  "seed " + std::to_string(seed) + " scene " + std::to_string(index) + " (" +
                      s.part_name + ")");
  }
}

// Generated scenes (seed 2) where a wrong pose won verification: 10, the wedge fitted upside
// down onto a clutter box of its own size (tipped off its stable placements, floating above the
// table); 103, the T-block's top flush with the end of a plank whose top goes on over the
// block's next face.
TEST(Localizer, PartsFittedIntoClutterLoseToTheTruth) {
  expectGeneratedScenesLocated(2, {10, 103});
}

// Generated scenes (seed 3) once missed. Not found before jumps were taken across up to 8
// pixels without return: 132, the L-bracket standing on its side, the far side of its tall leg
// seen edge-on; 65, the wedge, its sloping face grazing the sensor's rays. Its half-turn twin
// reported before refined poses were snapped onto a placement up to 15 degrees off it: 96, the
// L-bracket lying flat, which the free fit tipped 12 degrees to suit its thin leg. Not found
// while model faces up to 9 mm above the table (twice the fine tolerance at 2 mm noise) were
// taken as explained by the table: 152, the L-bracket on its back, its tall leg under a bar,
// its 8 mm leg all that is seen.
TEST(Localizer, PartsOnceMissedInGeneratedScenesAreFound) {
  expectGeneratedScenesLocated(3, {132, 65, 96, 152});
}

TEST(Localizer, AbsentPartIsNotFoundWithTheBestScoreSeen) {
  Scene scene = figure1();
  const PolyhedronPtr model = scene.body("A").geometry;
  scene.removeBody("A");
  const Localizer localizer(model);
  const LocateReport report = localizer.locate(render(scene, 0.001, 9), optionsFor(scene, 0.001));
  EXPECT_FALSE(report.found);
  EXPECT_LT(report.best_score_seen, LocateOptions().min_score);
  EXPECT_FALSE(report.stage.reason.empty());
}

TEST(Localizer, RejectsEmptyMapsAndModels) {
  const Scene scene = figure1();
  const Localizer localizer(scene.body("A").geometry);
  DepthMap zero(CameraModel::fromRangeFinder(scene.range_finder));
  EXPECT_THROW(localizer.locate(zero), InputError);
  EXPECT_THROW(localizer.locate(DepthMap()), InputError);
  EXPECT_THROW(Localizer(nullptr), ContractViolation) << "a caller's bug, not bad input";
}

TEST(Localizer, PoseErrorIsSymmetryAware) {
  const std::vector<Pose> sym = symmetryTransforms(Polyhedron::box({0.1, 0.2, 0.3}));
  Pose truth = yawPose(0.1, 0.2, 0.3);
  Pose flipped = truth * sym[1];
  EXPECT_GT(symmetricPoseError(truth, flipped, {}).rotation, 1.0);
  EXPECT_LT(symmetricPoseError(truth, flipped, sym).rotation, 1e-9);
  Pose moved = truth;
  moved.translation().x() += 0.003;
  EXPECT_NEAR(symmetricPoseError(truth, moved, sym).translation, 0.003, 1e-12);
}

// ---- handey-cli locate ----

struct Rendered {
  std::string scene, png, camera;
};

Rendered renderToFiles(const Scene& scene, const std::string& tag) {
  const std::string dir = test::tempDir();
  Rendered r{dir + "/" + tag + ".scene.json", dir + "/" + tag + ".png", dir + "/" + tag + ".json"};
  saveScene(scene, r.scene);
  writeDepthPng(render(scene, 0.001, 2), r.png, r.camera);
  return r;
}

TEST(LocateCli, PrintsThePoseInCameraAndWorld) {
  const Scene scene = figure1();
  const Rendered r = renderToFiles(scene, "fig1");
  const auto res = test::runCli("locate --scene " + r.scene + " --part A --depth " + r.png +
                                " --camera " + r.camera);
  ASSERT_EQ(res.exit_code, 0) << res.err;
  for (const char* key : {"\"cam_R_m2c\"", "\"cam_t_m2c\"", "\"pose_world\"", "\"score\"",
                          "\"matches\"", "\"equivalent\"", "\"alternatives\"", "\"timing_ms\""})
    EXPECT_NE(res.out.find(key), std::string::npos) << key;
  EXPECT_NE(res.out.find("\"status\": \"found\""), std::string::npos) << res.out;
  // The part lies on the table: the resting prior finds it too; it needs the V-area.
  const std::string inputs = " --part A --depth " + r.png + " --camera " + r.camera;
  EXPECT_EQ(test::runCli("locate --scene " + r.scene + inputs + " --resting").exit_code, 0);
  const auto bad = test::runCli("locate --scene " + r.scene + inputs + " --resting --no-region");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--resting"), std::string::npos) << bad.err;
}

TEST(LocateCli, AbsentPartExitsOneWithBestScore) {
  Scene scene = figure1();
  const Rendered with_a = renderToFiles(scene, "with");
  scene.removeBody("A");
  // The depth map of a world without A, searched with the scene that has A's model.
  const std::string dir = test::tempDir();
  writeDepthPng(render(scene, 0.001, 2), dir + "/no_a.png", dir + "/no_a.json");
  const auto res = test::runCli("locate --scene " + with_a.scene + " --part A --depth " + dir +
                                "/no_a.png --camera " + dir + "/no_a.json");
  EXPECT_EQ(res.exit_code, 1) << res.err;
  EXPECT_NE(res.out.find("\"best_score_seen\""), std::string::npos);
  EXPECT_NE(res.out.find("not_found"), std::string::npos);
  EXPECT_EQ(res.out.find("cam_R_m2c"), std::string::npos) << "no invented pose";
}

TEST(LocateCli, BadInputExitsTwo) {
  const Scene scene = figure1();
  const Rendered r = renderToFiles(scene, "bad");
  const std::string dir = test::tempDir();
  // Unknown part, a non-part body, neither or both inputs.
  auto run = [&](const std::string& args) {
    return test::runCli("locate --scene " + r.scene + args);
  };
  auto res = run(" --part Z --depth " + r.png + " --camera " + r.camera);
  EXPECT_EQ(res.exit_code, 2);
  EXPECT_NE(res.err.find("Z"), std::string::npos);
  res = run(" --part table --depth " + r.png + " --camera " + r.camera);
  EXPECT_EQ(res.exit_code, 2);
  res = run(" --part A");
  EXPECT_EQ(res.exit_code, 2);
  // Empty file, all-zero map, wrongly sized image, camera JSON without cam_K.
  { std::ofstream(dir + "/empty.png"); }
  res = run(" --part A --depth " + dir + "/empty.png --camera " + r.camera);
  EXPECT_EQ(res.exit_code, 2);
  EXPECT_NE(res.err.find("empty.png"), std::string::npos) << res.err;
  const DepthMap zero(CameraModel::fromRangeFinder(scene.range_finder));
  writeDepthPng(zero, dir + "/zero.png", dir + "/zero.json");
  res = run(" --part A --depth " + dir + "/zero.png --camera " + dir + "/zero.json");
  EXPECT_EQ(res.exit_code, 2);
  EXPECT_NE(res.err.find("zero.png"), std::string::npos) << res.err;
  CameraModel small = CameraModel::fromRangeFinder(scene.range_finder);
  small.width = 320;
  small.height = 240;
  DepthMap small_map(small);
  small_map.at(5, 5) = 1.0f;
  writeDepthPng(small_map, dir + "/small.png", dir + "/small.json");
  res = run(" --part A --depth " + dir + "/small.png --camera " + r.camera);
  EXPECT_EQ(res.exit_code, 2);
  EXPECT_NE(res.err.find("small.png"), std::string::npos) << res.err;
  std::string camera_text;
  {
    std::ifstream in(r.camera);
    camera_text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto k = camera_text.find("\"cam_K\"");
  ASSERT_NE(k, std::string::npos);
  {
    std::string broken = camera_text;
    broken.replace(k, 7, "\"cam_X\"");
    std::ofstream(dir + "/nok.json") << broken;
  }
  res = run(" --part A --depth " + r.png + " --camera " + dir + "/nok.json");
  EXPECT_EQ(res.exit_code, 2);
  EXPECT_NE(res.err.find("cam_K"), std::string::npos) << res.err;
}

TEST(LocateCli, PartOutOfViewExitsTwo) {
  // The range finder tilted by 45 degrees: it sees the far end of the table, not the V-area.
  Scene scene = figure1();
  const Rendered r = renderToFiles(scene, "view");
  Scene away = scene;
  Pose up = away.range_finder.pose;
  up.linear() =
      up.linear() * Eigen::AngleAxisd(45 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  away.range_finder.pose = up;
  const std::string dir = test::tempDir();
  writeDepthPng(render(away, 0.001, 2), dir + "/up.png", dir + "/up.json");
  const auto res = test::runCli("locate --scene " + r.scene + " --part A --depth " + dir +
                                "/up.png --camera " + dir + "/up.json");
  EXPECT_EQ(res.exit_code, 2) << res.out;
  EXPECT_NE(res.err.find("out of view"), std::string::npos) << res.err;
}

}  // namespace
}  // namespace handey
