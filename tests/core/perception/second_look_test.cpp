#include "core/perception/second_look.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bench/locate_bench.hpp"
#include "core/common/error.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/robot/gripper.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

PolyhedronPtr partB() {
  for (const BenchPart& part : loadBundledParts(test::modelPath("parts"))) {
    if (part.name == "part_b") return part.model;
  }
  return nullptr;
}

// Part B upside down on the table (its groove against the table, hidden from every sensor
// above it), turned by `yaw` about the vertical, its centre of mass over (x, y).
Pose grooveDown(const Polyhedron& b, double x, double y, double yaw) {
  Pose pose = Pose::Identity();
  pose.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  double lowest = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& v : b.vertices()) lowest = std::min(lowest, (pose.linear() * v).z());
  const Eigen::Vector3d com = pose.linear() * b.centerOfMass();
  pose.translation() = Eigen::Vector3d(x - com.x(), y - com.y(), -lowest);
  return pose;
}

// The same solid turned half about the vertical through its centre of mass.
Pose halfTurned(const Polyhedron& model, const Pose& pose) {
  const Eigen::Vector3d c = pose * model.centerOfMass();
  Pose turn = Pose::Identity();
  turn.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  turn.translation() = c - turn.linear() * c;
  return turn * pose;
}

// The map the range finder takes of the part alone, moved by `motion` from `pose`.
DepthMap shown(const PolyhedronPtr& model, const Pose& motion, const Pose& pose,
               const CameraModel& camera, double noise, uint64_t seed) {
  RangeSimOptions sim;
  sim.noise_sigma = noise;
  sim.seed = seed;
  return RangeFinderSim({SimMesh{model, motion * pose, false}}, noise).render(camera, sim);
}

DepthMap exact(const std::vector<SimMesh>& solids, const CameraModel& camera) {
  RangeSimOptions sim;
  sim.noise_sigma = 0.0;
  return RangeFinderSim(solids, 0.0).render(camera, sim);
}

SecondLookOptions showAt(const Scene& scene, const Localizer& localizer) {
  SecondLookOptions options;
  options.show_point = 0.5 * (scene.v_area.min + scene.v_area.max);
  options.show_point.z() = 0.25;
  options.symmetries = localizer.symmetries();
  return options;
}

// Part B groove down in Figure 1's V-area, seen by its range finder.
class SecondLook : public ::testing::Test {
 protected:
  const Scene scene = figure1();
  const CameraModel camera = CameraModel::fromRangeFinder(scene.range_finder);
  const PolyhedronPtr b = partB();
  const Localizer localizer{b};
  const Pose lying = grooveDown(*b, 0.50, 0.05, 0.4);
};

TEST_F(SecondLook, TellsPartBFromItsHalfTurnWithTheGrooveAgainstTheTable) {
  const std::vector<Pose> candidates{lying, halfTurned(*b, lying)};
  // The premise: from where the range finder is, the two look the same (only the groove and
  // its closed end tell them apart, and they face the table).
  EXPECT_LE(viewDifference(exact({SimMesh{b, candidates[0], false}}, camera),
                           exact({SimMesh{b, candidates[1], false}}, camera)),
            2);

  const SecondLookPlan plan =
      planSecondLook(localizer, candidates, camera, showAt(scene, localizer));
  ASSERT_TRUE(plan.informative) << plan.turn;
  EXPECT_EQ(plan.pairs, 1);
  EXPECT_EQ(plan.pairs_told_apart, 1);
  EXPECT_GE(plan.difference_px, 30);
  EXPECT_FALSE(plan.turn.empty());
  // A turn the arm cannot show is not taken; none at all: no look.
  SecondLookOptions refusing = showAt(scene, localizer);
  const Eigen::Matrix3d chosen = plan.motion.linear();
  refusing.feasible = [&](const Pose& motion) { return !motion.linear().isApprox(chosen, 1e-9); };
  const SecondLookPlan other = planSecondLook(localizer, candidates, camera, refusing);
  EXPECT_EQ(other.turns_infeasible, 1);
  EXPECT_NE(other.turn, plan.turn);
  refusing.feasible = [](const Pose&) { return false; };
  const SecondLookPlan none = planSecondLook(localizer, candidates, camera, refusing);
  EXPECT_FALSE(none.informative);
  EXPECT_EQ(none.turns_infeasible, none.turns_considered);
  EXPECT_GT(none.turns_infeasible, 0);
  // Whichever of the two the part was, the second map says so.
  for (int truth = 0; truth < 2; ++truth) {
    for (double noise : {0.0005, 0.002}) {
      const DepthMap second = shown(b, plan.motion, candidates[truth], camera, noise, 7 + truth);
      ResolveOptions resolve;
      resolve.noise_sigma = noise;
      const SecondLookVerdict verdict =
          resolveSecondLook(localizer, candidates, plan.motion, second, resolve);
      EXPECT_TRUE(verdict.decisive) << "truth " << truth << ", noise " << noise;
      EXPECT_EQ(verdict.chosen, truth) << "noise " << noise;
      ASSERT_EQ(verdict.remaining.size(), 1u);
      EXPECT_EQ(verdict.remaining.front(), truth);
      ASSERT_EQ(verdict.cost.size(), 2u);
      EXPECT_GT(verdict.cost[1 - truth], verdict.cost[truth] + resolve.decisive_gap);
      EXPECT_GT(verdict.pixels, 100);
    }
  }
}

TEST_F(SecondLook, CandidatesThatAreOnePoseNeedNoLook) {
  Pose nudged = lying;
  nudged.translation() += Eigen::Vector3d(0.002, -0.001, 0.0);
  const SecondLookPlan same =
      planSecondLook(localizer, {lying, nudged}, camera, showAt(scene, localizer));
  EXPECT_FALSE(same.informative);
  EXPECT_EQ(same.pairs, 0);
  EXPECT_EQ(poseGroups({lying, nudged, halfTurned(*b, lying)}, localizer.symmetries(), {}),
            (std::vector<int>{0, 0, 2}));

  // The hex prism's symmetric poses are the same solid: nothing to tell apart.
  PolyhedronPtr prism;
  for (const BenchPart& part : loadBundledParts(test::modelPath("parts"))) {
    if (part.name == "hex_prism") prism = part.model;
  }
  ASSERT_NE(prism, nullptr);
  const Localizer prism_localizer(prism);
  ASSERT_GT(prism_localizer.symmetries().size(), 1u);
  Pose standing = Pose::Identity();
  standing.translation() = Eigen::Vector3d(0.5, 0.0, 0.0);
  const SecondLookPlan symmetric =
      planSecondLook(prism_localizer, {standing, standing * prism_localizer.symmetries()[1]},
                     camera, showAt(scene, prism_localizer));
  EXPECT_FALSE(symmetric.informative);
  EXPECT_EQ(symmetric.pairs, 0);
}

// Generated scenes (seed 1) whose first map leaves part B's or part A's half turn open: 21 and
// 58 answered the half turn, 59 answered right beside four wrong alternatives.
TEST_F(SecondLook, LooksSettleGeneratedScenesTheFirstMapLeftOpen) {
  const std::vector<BenchPart> parts = loadBundledParts(test::modelPath("parts"));
  BenchGeneratorOptions generator_options;
  generator_options.seed = 1;
  const LocateBenchGenerator generator(figure1(), parts, generator_options);
  const Gripper gripper(scene.gripper);
  for (int index : {21, 58, 59}) {
    const BenchScene s = generator.generate(index);
    const Localizer localizer(parts[static_cast<size_t>(s.part)].model);
    const LocateOptions options = generator.locateOptions(s);
    const DepthMap map = generator.render(s);
    const LocateReport report = localizer.locate(map, options);
    ASSERT_TRUE(report.found) << "scene " << index << ": " << report.stage.reason;
    ASSERT_FALSE(report.alternatives.empty()) << "scene " << index;
    const std::vector<Pose> candidates = lookCandidates(report);

    SecondLookOptions plan_options;
    plan_options.show_point = showPointAbove(map, options.region, 0.12);
    plan_options.symmetries = localizer.symmetries();
    plan_options.held = gripperHolding(gripper, localizer.model(), candidates.front()).solids;
    ASSERT_EQ(plan_options.held.size(), 4u) << "scene " << index;
    ResolveOptions resolve;
    resolve.noise_sigma = s.noise_sigma;
    int looks = 0;
    const LookSequence sequence =
        lookAgain(localizer, candidates, generator.camera(), plan_options, resolve, 3,
                  [&](const Pose& motion) {
                    // The whole world, the part and the gripper where the arm holds them.
                    BenchScene moved = s;
                    moved.truth = motion * s.truth;
                    moved.render_seed = s.render_seed + 1 + looks++;
                    return generator.render(moved, movedBy(plan_options.held, motion));
                  });
    EXPECT_TRUE(sequence.settled) << "scene " << index;
    EXPECT_GE(sequence.looks, 1) << "scene " << index;
    EXPECT_EQ(sequence.turns.size(), static_cast<size_t>(sequence.looks));
    const PoseError error =
        symmetricPoseError(s.truth, candidates[sequence.answer], localizer.symmetries());
    EXPECT_LT(error.translation, 0.005) << "scene " << index << " answer " << sequence.answer;
    EXPECT_LT(error.rotation, 3.0 * kPi / 180.0) << "scene " << index;
  }
}

TEST_F(SecondLook, HoldsThePartAboveEverythingTheMapSawInTheRegion) {
  Scene cell = figure1();
  for (const char* c : {"clutter_1", "clutter_2", "clutter_3", "A"}) cell.removeBody(c);
  Pose tower = Pose::Identity();
  tower.translation() = Eigen::Vector3d(0.60, -0.10, 0.10);
  test::addBox(cell, "tower", BodyRole::Clutter, {0.04, 0.04, 0.20}, tower);
  // Outside the region's footprint: ignored however tall.
  Pose outside = Pose::Identity();
  outside.translation() = Eigen::Vector3d(0.30, 0.30, 0.15);
  test::addBox(cell, "outside", BodyRole::Clutter, {0.04, 0.04, 0.30}, outside);
  RangeSimOptions sim;
  sim.noise_sigma = 0.0;
  const DepthMap map = renderDepth(cell, CameraModel::fromRangeFinder(cell.range_finder), sim);
  const SearchRegion region{cell.v_area.min, cell.v_area.max};
  const Eigen::Vector3d point = showPointAbove(map, region, 0.12);
  EXPECT_NEAR(point.x(), 0.5 * (region.min.x() + region.max.x()), 1e-9);
  EXPECT_NEAR(point.y(), 0.5 * (region.min.y() + region.max.y()), 1e-9);
  EXPECT_NEAR(point.z(), 0.20 + 0.12, 1e-3);
}

TEST_F(SecondLook, TheGripperHoldsThePartAcrossItsNarrowestWidth) {
  const Gripper gripper(scene.gripper);
  // A box 60 x 30 x 40 mm turned by 30 degrees: the jaws close across its 30 mm.
  const Polyhedron box = Polyhedron::box({0.06, 0.03, 0.04});
  Pose pose = Pose::Identity();
  pose.linear() = Eigen::AngleAxisd(kPi / 6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0.5, 0.1, 0.02);
  const GripperHold hold = gripperHolding(gripper, box, pose);
  ASSERT_TRUE(hold.ok);
  EXPECT_NEAR(hold.opening, 0.03, 1e-9);
  const std::vector<SimMesh>& held = hold.solids;
  ASSERT_EQ(held.size(), 4u);
  // Approach straight down, the jaws closing across the box.
  EXPECT_NEAR((hold.gripper.linear().col(2) + Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-9);
  const Eigen::Vector3d across = pose.linear() * Eigen::Vector3d::UnitY();
  const SimMesh& left = held[Gripper::kFingerLeft];
  const SimMesh& right = held[Gripper::kFingerRight];
  // The fingers' centres lie on the closing line through the box's centre, a finger's half
  // thickness outside its faces, their tips at the box's middle height.
  const Eigen::Vector3d gap = left.pose.translation() - right.pose.translation();
  EXPECT_NEAR(std::abs(gap.dot(across)), 0.03 + gripper.boxSize(Gripper::kFingerLeft).y(), 1e-9);
  EXPECT_NEAR(gap.cross(across).norm(), 0.0, 1e-9);
  const Eigen::Vector3d mid = 0.5 * (left.pose.translation() + right.pose.translation());
  EXPECT_NEAR((mid - pose.translation()).head<2>().norm(), 0.0, 1e-9);
  EXPECT_NEAR(left.pose.translation().z() - 0.5 * gripper.boxSize(Gripper::kFingerLeft).z(), 0.02,
              1e-9);
  // Wider than the jaws open in every direction: no grasp.
  const GripperHold none = gripperHolding(gripper, Polyhedron::box({0.2, 0.2, 0.05}), pose);
  EXPECT_FALSE(none.ok);
  EXPECT_TRUE(none.solids.empty());
}

TEST_F(SecondLook, BadInputIsRefused) {
  const SecondLookOptions options = showAt(scene, localizer);
  test::expectError([&] { planSecondLook(localizer, {}, camera, options); }, "", "candidates",
                    "no candidate pose");
  Pose nan = Pose::Identity();
  nan.translation().x() = std::numeric_limits<double>::quiet_NaN();
  test::expectError(
      [&] {
        planSecondLook(localizer, {Pose::Identity(), nan}, camera, options);
      },
      "", "candidates", "not finite");
  SecondLookOptions nowhere = options;
  nowhere.show_point.z() = std::numeric_limits<double>::infinity();
  test::expectError([&] { planSecondLook(localizer, {Pose::Identity()}, camera, nowhere); }, "",
                    "show_point", "not finite");
  const DepthMap empty(camera);
  test::expectError(
      [&] { resolveSecondLook(localizer, {Pose::Identity()}, Pose::Identity(), empty); }, "",
      "depth", "no valid pixel");
  test::expectError([&] { resolveSecondLook(localizer, {Pose::Identity()}, nan, empty); }, "",
                    "motion", "not finite");
  test::expectError(
      [&] {
        showPointAbove(empty, {scene.v_area.min, scene.v_area.max}, 0.1);
      },
      "", "depth", "no valid pixel");
}

// ---- handey-cli: locate says how to look again; render-depth --move takes that map; locate
// with it answers the pose it shows ----

std::string poseArgument(const nlohmann::json& pose) {
  std::ostringstream out;
  out.precision(17);
  const auto& xyz = pose.at("xyz");
  const auto& rpy = pose.at("rpy");
  out << xyz[0].get<double>() << "," << xyz[1].get<double>() << "," << xyz[2].get<double>() << ","
      << rpy[0].get<double>() << "," << rpy[1].get<double>() << "," << rpy[2].get<double>();
  return out.str();
}

TEST(SecondLookCli, LocateSaysHowToLookAgainAndTheSecondMapDecides) {
  Scene scene = figure1();
  for (const char* c : {"clutter_1", "clutter_2", "clutter_3", "A"}) scene.removeBody(c);
  const PolyhedronPtr b = partB();
  ASSERT_NE(b, nullptr);
  Body part;
  part.name = "P";
  part.role = BodyRole::Part;
  part.shape.kind = Shape::Kind::Mesh;
  part.shape.mesh = test::modelPath("parts/part_b.stl");
  part.pose = grooveDown(*b, 0.49, 0.06, 0.4);
  scene.addBody(part);
  const Pose truth = part.pose;
  const std::string dir = test::tempDir();
  const std::string scene_path = dir + "/groove_down.scene.json";
  saveScene(scene, scene_path);
  ASSERT_EQ(test::runCli("render-depth --scene " + scene_path + " --out " + dir +
                         "/first.png --camera " + dir + "/first.json --seed 3")
                .exit_code,
            0);
  const std::string first =
      " --part P --resting --depth " + dir + "/first.png --camera " + dir + "/first.json";
  const test::CliResult located = test::runCli("locate --scene " + scene_path + first);
  ASSERT_EQ(located.exit_code, 0) << located.err;
  const nlohmann::json j = nlohmann::json::parse(located.out);
  ASSERT_EQ(j.at("alternatives").size(), 1u) << "the half turn is left open";
  ASSERT_TRUE(j.contains("second_look"));
  const nlohmann::json& look = j.at("second_look");
  EXPECT_EQ(look.at("distinct_poses"), 2);
  EXPECT_EQ(look.at("reach_checked"), true);  // the turn is one the PUMA can show
  ASSERT_EQ(look.at("informative"), true);
  EXPECT_FALSE(look.at("turn").get<std::string>().empty());
  const std::string motion = poseArgument(look.at("motion"));

  ASSERT_EQ(test::runCli("render-depth --scene " + scene_path + " --out " + dir +
                         "/second.png --camera " + dir +
                         "/second.json --seed 4 --move P --motion " + motion)
                .exit_code,
            0);
  const std::string second = " --second-depth " + dir + "/second.png --second-camera " + dir +
                             "/second.json --second-motion " + motion;
  const test::CliResult decided = test::runCli("locate --scene " + scene_path + first + second);
  ASSERT_EQ(decided.exit_code, 0) << decided.err;
  const nlohmann::json k = nlohmann::json::parse(decided.out);
  EXPECT_EQ(k.at("second_look").at("result").at("settled"), true);
  EXPECT_EQ(k.at("second_look").at("result").at("remaining").size(), 1u);
  EXPECT_TRUE(k.at("alternatives").empty());
  const auto& xyz = k.at("pose_world").at("xyz");
  const auto& rpy = k.at("pose_world").at("rpy");
  const Pose answer = poseFromXyzRpy(Eigen::Vector3d(xyz[0], xyz[1], xyz[2]),
                                     Eigen::Vector3d(rpy[0], rpy[1], rpy[2]));
  const PoseError error = symmetricPoseError(truth, answer, {});
  EXPECT_LT(error.translation, 0.005);
  EXPECT_LT(error.rotation, 3.0 * kPi / 180.0);

  // Bad input: the second map without its camera or motion; a move without a motion or of a
  // body the scene does not have.
  auto code = [&](const std::string& args) { return test::runCli(args).exit_code; };
  EXPECT_EQ(code("locate --scene " + scene_path + first + " --second-depth " + dir + "/second.png"),
            2);
  EXPECT_EQ(code("locate --scene " + scene_path + first + " --second-depth " + dir +
                 "/second.png --second-camera " + dir + "/second.json --second-motion 1,2,3"),
            2);
  const std::string render =
      "render-depth --scene " + scene_path + " --out " + dir + "/x.png --camera " + dir + "/x.json";
  EXPECT_EQ(code(render + " --move P"), 2);
  const test::CliResult unknown = test::runCli(render + " --move Q --motion " + motion);
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("'Q'"), std::string::npos) << unknown.err;
}

}  // namespace
}  // namespace handey
