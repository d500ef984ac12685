#include "core/collision/collision_world.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include "core/collision/mesh_collision.hpp"
#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/arm_configs.hpp"
#include "tests/support/name_pairs.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::graspA;
using test::homeOf;
using test::randomWithinLimits;

constexpr unsigned kSeed = 20240611;

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

bool hasPair(const CollisionReport& report, const std::string& a, const std::string& b) {
  return test::hasPair(report.pairs, a, b);
}

int linkIndexByName(const ArmModel& arm, const std::string& name) {
  for (size_t k = 0; k < arm.links().size(); ++k) {
    if (arm.links()[k].name == name) return static_cast<int>(k);
  }
  return -1;
}

// ---- brute force: every pair the world does not disable, by the mesh-only FCL path -------

struct Placed {
  std::string name;
  std::vector<std::pair<PolyhedronPtr, Pose>> pieces;  // polyhedron and its world pose
};

std::vector<Placed> movingObjects(const CollisionWorld& world, const Eigen::VectorXd& q,
                                  double opening, const Scene& scene,
                                  const std::optional<HeldPart>& held) {
  std::vector<Placed> out;
  const ArmModel& arm = world.arm();
  const std::vector<Pose> poses = arm.linkPoses(q);
  for (size_t k = 0; k < arm.links().size(); ++k) {
    Placed p{arm.links()[k].name, {}};
    for (const LinkGeometry& g : arm.links()[k].collision) {
      p.pieces.emplace_back(g.shape, poses[k] * g.origin);
    }
    if (!p.pieces.empty()) out.push_back(p);
  }
  const Pose tool = arm.toolPose(q);
  for (const GripperBox& box : world.gripper().boxes(opening)) {
    out.push_back({box.name,
                   {{std::make_shared<Polyhedron>(Polyhedron::box(box.size)),
                     tool * world.gripper().mountPose() * box.pose}}});
  }
  if (held) {
    out.push_back({held->name, {{scene.body(held->name).geometry, tool * held->in_tool}}});
  }
  return out;
}

std::vector<Placed> staticObjects(const Scene& scene, const std::optional<HeldPart>& held) {
  std::vector<Placed> out;
  for (const Body& body : scene.bodies()) {
    if (body.role == BodyRole::Clutter) continue;
    if (held && held->name == body.name) continue;
    PolyhedronPtr poly = body.shape.kind == Shape::Kind::Box
                             ? std::make_shared<Polyhedron>(Polyhedron::box(body.shape.box))
                             : body.geometry;
    out.push_back({body.name, {{poly, body.pose}}});
  }
  return out;
}

struct BruteForce {
  std::set<std::pair<std::string, std::string>> colliding;  // sorted names
  double clearance = std::numeric_limits<double>::infinity();
  std::pair<std::string, std::string> closest;
};

std::pair<std::string, std::string> sorted(std::string a, std::string b) {
  if (b < a) std::swap(a, b);
  return {a, b};
}

BruteForce bruteForce(const CollisionWorld& world, const Scene& scene, const Eigen::VectorXd& q,
                      double opening, const std::optional<HeldPart>& held, bool distances) {
  BruteForce out;
  const std::vector<Placed> moving = movingObjects(world, q, opening, scene, held);
  const std::vector<Placed> statics = staticObjects(scene, held);
  // The pairs the world checks: all but its disabled ones and the held part between the
  // fingers.
  std::vector<std::pair<const Placed*, const Placed*>> pairs;
  auto checked = [&](const Placed& a, const Placed& b) {
    if (world.isDisabled(a.name, b.name)) return false;
    return !(held && (a.name == held->name || b.name == held->name) &&
             (a.name.rfind("gripper/finger", 0) == 0 || b.name.rfind("gripper/finger", 0) == 0));
  };
  for (size_t i = 0; i < moving.size(); ++i) {
    for (const Placed& s : statics) {
      if (checked(moving[i], s)) pairs.emplace_back(&moving[i], &s);
    }
    for (size_t j = i + 1; j < moving.size(); ++j) {
      if (checked(moving[i], moving[j])) pairs.emplace_back(&moving[i], &moving[j]);
    }
  }
  for (const auto& [a, b] : pairs) {
    for (const auto& [pa, xa] : a->pieces) {
      for (const auto& [pb, xb] : b->pieces) {
        if (meshesCollide(*pa, xa, *pb, xb)) out.colliding.insert(sorted(a->name, b->name));
      }
    }
  }
  if (!out.colliding.empty()) {
    out.clearance = 0.0;
    return out;
  }
  if (!distances) return out;
  for (const auto& [a, b] : pairs) {
    for (const auto& [pa, xa] : a->pieces) {
      for (const auto& [pb, xb] : b->pieces) {
        const double d = meshDistance(*pa, xa, *pb, xb);
        if (d < out.clearance) {
          out.clearance = d;
          out.closest = sorted(a->name, b->name);
        }
      }
    }
  }
  return out;
}

std::set<std::pair<std::string, std::string>> sortedPairs(const CollisionReport& report) {
  std::set<std::pair<std::string, std::string>> out;
  for (const auto& [a, b] : report.pairs) out.insert(sorted(a, b));
  return out;
}

// ---- the bundled workcell -------------------------------------------------------------

class Figure1 : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = figure1();
    world_ = std::make_unique<CollisionWorld>(makeCollisionWorld(scene_));
  }
  Scene scene_;
  std::unique_ptr<CollisionWorld> world_;
};

TEST_F(Figure1, HomeIsFree) {
  CollisionQuery query;
  query.all_pairs = true;
  query.want_clearance = true;
  const CollisionReport report = world_->check(homeOf(scene_), -1.0, std::nullopt, query);
  EXPECT_FALSE(report.collision);
  EXPECT_TRUE(report.pairs.empty());
  EXPECT_GT(report.clearance, 0.0);
  EXPECT_FALSE(report.closest_pair.first.empty());
}

TEST_F(Figure1, ArmFoldedIntoTheTableCollidesAndNamesThePair) {
  // Upper arm at its joint-2 limit, elbow folded a quarter turn down: the forearm and the
  // wrist go through the table top (the shoulder is 0.5 m above it, the tool ends 0.16 m
  // below it).
  Eigen::VectorXd q(6);
  q << 0.0, -0.7853981633974483, -1.5707963267948966, 0.0, 0.0, 0.0;
  ASSERT_LT(world_->arm().toolPose(q).translation().z(), 0.0);
  CollisionQuery query;
  query.all_pairs = true;
  const CollisionReport report = world_->check(q, 0.08, std::nullopt, query);
  ASSERT_TRUE(report.collision);
  bool link_table = false;
  for (const auto& [a, b] : report.pairs) {
    if (b == "table" && linkIndexByName(world_->arm(), a) >= 0) link_table = true;
  }
  EXPECT_TRUE(link_table) << "expected a (link, table) pair";
  // The first-contact answer (no all_pairs) still names a pair.
  const CollisionReport first = world_->check(q, 0.08);
  ASSERT_TRUE(first.collision);
  ASSERT_EQ(first.pairs.size(), 1u);
  EXPECT_TRUE(hasPair(report, first.pairs[0].first, first.pairs[0].second));
}

TEST_F(Figure1, AdjacentLinksAreNeverReported) {
  std::mt19937 rng(kSeed);
  const ArmModel& arm = world_->arm();
  CollisionQuery query;
  query.all_pairs = true;
  int self_hits = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::VectorXd q = randomWithinLimits(arm, rng);
    const CollisionReport report = world_->check(q, 0.04, std::nullopt, query);
    for (const auto& [a, b] : report.pairs) {
      const int ia = linkIndexByName(arm, a), ib = linkIndexByName(arm, b);
      if (ia >= 0 && ib >= 0) {
        ++self_hits;
        EXPECT_NE(std::abs(ia - ib), 1) << a << " / " << b << " reported, seed " << kSeed;
      }
      // The gripper is mounted on the tool link: never a pair with it.
      if (a.rfind("gripper/", 0) == 0 || b.rfind("gripper/", 0) == 0) {
        EXPECT_NE(ia, static_cast<int>(arm.links().size()) - 1);
        EXPECT_NE(ib, static_cast<int>(arm.links().size()) - 1);
      }
    }
  }
  // Not vacuous: the sample does fold the arm onto itself.
  EXPECT_GT(self_hits, 0);
}

TEST_F(Figure1, ClutterIsIgnored) {
  // Put clutter_1 where the fingers are at home: invisible to the planner, so no collision;
  // the same box as an obstacle is reported.
  const Eigen::VectorXd home = homeOf(scene_);
  const Pose finger = world_->arm().toolPose(home) * world_->gripper().mountPose() *
                      world_->gripper().boxes(0.08)[Gripper::kFingerLeft].pose;
  Scene moved = scene_;
  moved.setPose("clutter_1", finger);
  const CollisionWorld clutter_world = makeCollisionWorld(moved);
  const std::vector<std::string> names = clutter_world.bodyNames();
  EXPECT_EQ(std::count(names.begin(), names.end(), "clutter_1"), 0);
  EXPECT_FALSE(clutter_world.check(home, 0.08).collision);

  Scene as_obstacle;
  as_obstacle = moved;
  Body body = *as_obstacle.findBody("clutter_1");
  as_obstacle.removeBody("clutter_1");
  body.role = BodyRole::Obstacle;
  as_obstacle.addBody(body);
  const CollisionWorld obstacle_world = makeCollisionWorld(as_obstacle);
  const CollisionReport report = obstacle_world.check(home, 0.08);
  ASSERT_TRUE(report.collision);
  EXPECT_EQ(report.pairs[0].second, "clutter_1");
}

TEST_F(Figure1, FingersAroundPartAndIgnoredBodies) {
  const Eigen::VectorXd q = graspA();
  CollisionQuery all;
  all.all_pairs = true;
  const CollisionReport open = world_->check(q, 0.08, std::nullopt, all);
  EXPECT_FALSE(open.collision) << (open.pairs.empty()
                                       ? ""
                                       : open.pairs[0].first + "/" + open.pairs[0].second);
  // Closed jaws go through A (0.04 m wide): reported with A's name...
  const CollisionReport closed = world_->check(q, 0.0, std::nullopt, all);
  ASSERT_TRUE(closed.collision);
  for (const auto& [a, b] : closed.pairs) EXPECT_EQ(b, "A") << a << "/" << b;
  // ...unless A is left out, as for the part being grasped.
  all.ignore_bodies = {"A"};
  EXPECT_FALSE(world_->check(q, 0.0, std::nullopt, all).collision);
}

TEST_F(Figure1, HeldPartCollidingWithAnObstacleIsReportedWithItsName) {
  const Eigen::VectorXd q = graspA();
  const Pose tool = world_->arm().toolPose(q);
  const Pose a_world = scene_.body("A").pose;
  auto heldAt = [&](double lift) {
    Pose p = a_world;
    p.translation().z() += lift;
    return HeldPart{"A", tool.inverse() * p};
  };
  CollisionQuery all;
  all.all_pairs = true;
  // Lifted 5 mm above its place: the held part overlaps its own scene body, which is left out
  // while held, and nothing else.
  const CollisionReport lifted = world_->check(q, 0.04, heldAt(0.005), all);
  EXPECT_FALSE(lifted.collision) << (lifted.pairs.empty()
                                         ? ""
                                         : lifted.pairs[0].first + "/" + lifted.pairs[0].second);
  // Pushed 1 cm into the table.
  const CollisionReport pushed = world_->check(q, 0.04, heldAt(-0.01), all);
  ASSERT_TRUE(pushed.collision);
  EXPECT_TRUE(hasPair(pushed, "A", "table"));
  for (const auto& [a, b] : pushed.pairs) EXPECT_EQ(a, "A");
}

// part_margin: a part lying in the world counts as its bounding box grown by the margin, and
// the same part held keeps its exact shape.
TEST_F(Figure1, APartLyingInTheWorldHasTheMarginAndTheHeldPartIsExact) {
  CollisionWorldOptions options;
  options.part_margin = 0.003;
  const CollisionWorld padded = makeCollisionWorld(scene_, options);
  const Eigen::VectorXd q = graspA();
  CollisionQuery all;
  all.all_pairs = true;
  // The jaws open 45 mm around A (40 mm wide): 2.5 mm from it on either side.
  EXPECT_FALSE(world_->check(q, 0.045, std::nullopt, all).collision);
  const CollisionReport near = padded.check(q, 0.045, std::nullopt, all);
  ASSERT_TRUE(near.collision);
  for (const auto& [a, b] : near.pairs) EXPECT_EQ(b, "A") << a << "/" << b;
  EXPECT_FALSE(padded.check(q, 0.08, std::nullopt, all).collision) << "20 mm away is clear";
  // Held 2 mm above its place: exact, so clear of the table (a grown box would not be).
  const Pose tool = world_->arm().toolPose(q);
  Pose lifted = scene_.body("A").pose;
  lifted.translation().z() += 0.002;
  const HeldPart held{"A", tool.inverse() * lifted};
  EXPECT_FALSE(padded.check(q, 0.04, held, all).collision);
}

TEST_F(Figure1, HeldPartAgainstTheArmIsSelfCollision) {
  // A held far up the approach axis lies in the wrist: self-collision, named with A.
  const Eigen::VectorXd home = homeOf(scene_);
  Pose in_tool = Pose::Identity();
  in_tool.translation() = Eigen::Vector3d(-0.03, 0.0, -0.08);
  CollisionQuery query;
  query.environment = false;
  query.all_pairs = true;
  const CollisionReport report = world_->check(home, 0.08, HeldPart{"A", in_tool}, query);
  ASSERT_TRUE(report.collision);
  for (const auto& [a, b] : report.pairs) {
    EXPECT_TRUE(a == "A" || b == "A") << a << "/" << b;
  }
  query.self = false;
  query.environment = true;
  EXPECT_FALSE(world_->check(home, 0.08, HeldPart{"A", in_tool}, query).collision);
}

TEST_F(Figure1, APartWhollyInsideANonConvexBodyCollides) {
  // Part B's mesh scaled 5 times is a non-convex obstacle (FCL sees only its surface); A held
  // far out on the tool lies wholly inside its solid, touching no surface.
  Scene scene = scene_;
  Body vault;
  vault.name = "vault";
  vault.role = BodyRole::Obstacle;
  vault.shape.kind = Shape::Kind::Mesh;
  vault.shape.mesh = test::modelPath("parts/part_b.stl");
  vault.shape.mesh_resolved = vault.shape.mesh;
  vault.shape.scale = 5.0;
  vault.geometry = std::make_shared<Polyhedron>(Polyhedron::loadMesh(vault.shape.mesh, 5.0));
  vault.pose = Pose(Eigen::Translation3d(0.3, -0.6, 0.5));
  scene.addBody(vault);
  const CollisionWorld world = makeCollisionWorld(scene);
  const Eigen::VectorXd home = homeOf(scene_);
  const Pose a_world = vault.pose * Pose(Eigen::Translation3d(0.1, -0.1, -0.08));
  const HeldPart held{"A", world.arm().toolPose(home).inverse() * a_world};
  const Polyhedron& a = *scene.body("A").geometry;
  for (const Eigen::Vector3d& v : a.vertices()) {
    ASSERT_TRUE(vault.geometry->contains(vault.pose.inverse() * a_world * v));
  }
  CollisionQuery all;
  all.all_pairs = true;
  const CollisionReport report = world.check(home, 0.04, held, all);
  ASSERT_TRUE(report.collision);
  EXPECT_EQ(sortedPairs(report),
            (std::set<std::pair<std::string, std::string>>{sorted("A", "vault")}));
  EXPECT_EQ(bruteForce(world, scene, home, 0.04, held, false).colliding, sortedPairs(report));
}

TEST_F(Figure1, APairTouchingAtEveryAngleOfItsJointIsDisabledWithAWarning) {
  // A collar through the turret (link1) touches it whatever joint 1 does.
  Scene scene = scene_;
  Body collar;
  collar.name = "collar";
  collar.role = BodyRole::Obstacle;
  collar.shape.kind = Shape::Kind::Box;
  collar.shape.box = Eigen::Vector3d(0.3, 0.3, 0.01);
  collar.geometry = std::make_shared<Polyhedron>(Polyhedron::box(collar.shape.box));
  collar.pose = Pose(
      Eigen::Translation3d(scene_.robot.base_pose.translation() - Eigen::Vector3d(0, 0, 0.05)));
  scene.addBody(collar);
  const CollisionWorld world = makeCollisionWorld(scene);
  EXPECT_TRUE(world.isDisabled("link1", "collar"));
  bool warned = false;
  for (const std::string& w : world.warnings()) {
    warned =
        warned || (w.find("link1") != std::string::npos && w.find("collar") != std::string::npos);
  }
  EXPECT_TRUE(warned);
  CollisionQuery all;
  all.all_pairs = true;
  const Eigen::VectorXd home = homeOf(scene_);
  EXPECT_FALSE(hasPair(world.check(home, 0.08, std::nullopt, all), "link1", "collar"));
  // The pair does touch (the brute force is told nothing about it)...
  const std::vector<Placed> moving = movingObjects(world, home, 0.08, scene, std::nullopt);
  bool touches = false;
  for (const Placed& p : moving) {
    if (p.name != "link1") continue;
    for (const auto& [poly, pose] : p.pieces) {
      touches = touches || meshesCollide(*poly, pose, *collar.geometry, collar.pose);
    }
  }
  EXPECT_TRUE(touches);
  // ...and a real pair is not disabled this way.
  EXPECT_FALSE(world.isDisabled("link2", "collar"));
}

TEST_F(Figure1, AgreesWithBruteForceIncludingClearance) {
  std::mt19937 rng(kSeed + 1);
  const ArmModel& arm = world_->arm();
  const Pose grip = world_->gripper().gripPointInTool();
  int compared_clearances = 0, compared_collisions = 0;
  for (int i = 0; i < 24; ++i) {
    // Half the samples near the grasp of A (close to the table and the part), half anywhere.
    Eigen::VectorXd q = randomWithinLimits(arm, rng);
    if (i % 2 == 0) {
      std::normal_distribution<double> n(0.0, 0.08);
      q = graspA();
      for (int j = 0; j < 6; ++j) q[j] += n(rng);
    }
    const double opening = std::uniform_real_distribution<double>(0.0, 0.08)(rng);
    std::optional<HeldPart> held;
    if (i % 3 == 0) held = HeldPart{"A", grip * Pose(Eigen::Translation3d(-0.03, -0.01, -0.02))};
    CollisionQuery query;
    query.all_pairs = true;
    query.want_clearance = true;
    const CollisionReport report = world_->check(q, opening, held, query);
    const BruteForce truth = bruteForce(*world_, scene_, q, opening, held, true);
    EXPECT_EQ(sortedPairs(report), truth.colliding) << "sample " << i << ", seed " << kSeed + 1;
    ++compared_collisions;
    if (!truth.colliding.empty()) {
      EXPECT_EQ(report.clearance, 0.0);
      continue;
    }
    ++compared_clearances;
    EXPECT_NEAR(report.clearance, truth.clearance, 1e-6) << "sample " << i;
    if (std::abs(report.clearance - truth.clearance) < 1e-6) {
      EXPECT_EQ(sorted(report.closest_pair.first, report.closest_pair.second), truth.closest)
          << "sample " << i;
    }
    // The boolean check with early exit agrees.
    EXPECT_FALSE(world_->check(q, opening, held).collision);
  }
  EXPECT_GE(compared_clearances, 8);
  EXPECT_GE(compared_collisions, 24);
}

TEST_F(Figure1, ClearanceLimitCapsTheAnswer) {
  const Eigen::VectorXd home = homeOf(scene_);
  CollisionQuery query;
  query.want_clearance = true;
  const double exact = world_->check(home, 0.08, std::nullopt, query).clearance;
  ASSERT_GT(exact, 0.0);
  query.clearance_limit = 0.5 * exact;
  const CollisionReport capped = world_->check(home, 0.08, std::nullopt, query);
  EXPECT_EQ(capped.clearance, 0.5 * exact);
  EXPECT_TRUE(capped.closest_pair.first.empty());
  query.clearance_limit = 2.0 * exact;
  EXPECT_NEAR(world_->check(home, 0.08, std::nullopt, query).clearance, exact, 1e-12);
}

// ---- segment checks -----------------------------------------------------------------------

TEST_F(Figure1, SegmentCheckFindsAThinPlateBetweenFreeEnds) {
  Eigen::VectorXd q_a = homeOf(scene_), q_b = homeOf(scene_);
  q_a[0] = -1.2;
  q_b[0] = 1.2;
  // A 2 mm plate across the path of the cross-piece at q1 = 0.5 (t = 0.708, not a point of
  // the first bisection levels).
  Eigen::VectorXd q_plate = homeOf(scene_);
  q_plate[0] = 0.5;
  const Pose cross = world_->arm().toolPose(q_plate) * world_->gripper().mountPose() *
                     world_->gripper().boxes(0.08)[Gripper::kCrossPiece].pose;
  const Eigen::Vector3d c = cross.translation();
  const Eigen::Vector3d tangent = Eigen::Vector3d(-c.y(), c.x(), 0.0).normalized();
  Pose plate_pose = Pose::Identity();
  plate_pose.linear().col(0) = tangent;
  plate_pose.linear().col(1) = Eigen::Vector3d::UnitZ().cross(tangent);
  plate_pose.linear().col(2) = Eigen::Vector3d::UnitZ();
  plate_pose.translation() = c;
  Scene scene = scene_;
  Body plate;
  plate.name = "plate";
  plate.role = BodyRole::Obstacle;
  plate.shape.kind = Shape::Kind::Box;
  plate.shape.box = Eigen::Vector3d(0.002, 0.03, 0.03);
  plate.geometry = std::make_shared<Polyhedron>(Polyhedron::box(plate.shape.box));
  plate.pose = plate_pose;
  scene.addBody(plate);
  const CollisionWorld world = makeCollisionWorld(scene);

  ASSERT_FALSE(world.check(q_a, 0.08).collision);
  ASSERT_FALSE(world.check(q_b, 0.08).collision);
  ASSERT_FALSE(world.check(0.5 * (q_a + q_b), 0.08).collision);  // the middle misses it
  ASSERT_TRUE(world.check(q_plate, 0.08).collision);

  const SegmentReport report = world.checkSegment(q_a, q_b, 0.08);
  ASSERT_TRUE(report.collision);
  EXPECT_EQ(report.report.pairs.at(0).second, "plate");
  EXPECT_TRUE(world.check(report.q, 0.08).collision);
  EXPECT_NEAR(report.t, (0.5 + 1.2) / 2.4, 0.05);
  EXPECT_GE(report.steps, static_cast<int>(std::ceil(report.displacement_bound / 0.005)));
  EXPECT_GT(report.checked, 3);

  // The earliest option returns the first colliding sample along the segment.
  SegmentQuery earliest;
  earliest.earliest = true;
  const SegmentReport first = world.checkSegment(q_a, q_b, 0.08, std::nullopt, earliest);
  ASSERT_TRUE(first.collision);
  EXPECT_LE(first.t, report.t);
  const double dt = 1.0 / first.steps;
  EXPECT_FALSE(world.check(q_a + (first.t - dt) * (q_b - q_a), 0.08).collision);

  // Without the plate the same segment is free.
  const SegmentReport free = world_->checkSegment(q_a, q_b, 0.08);
  EXPECT_FALSE(free.collision);
  EXPECT_EQ(free.checked, free.steps + 1);
}

TEST_F(Figure1, SegmentResolutionBoundsTheDisplacementOfEveryPoint) {
  // Between consecutive samples no vertex of a link, the gripper or the held part moves more
  // than the resolution (checked on a fine subdivision of each step).
  std::mt19937 rng(kSeed + 2);
  const ArmModel& arm = world_->arm();
  const HeldPart held{
      "A", world_->gripper().gripPointInTool() * Pose(Eigen::Translation3d(-0.03, -0.01, -0.02))};
  auto points = [&](const Eigen::VectorXd& q) {
    std::vector<Eigen::Vector3d> out;
    for (const Placed& p : movingObjects(*world_, q, 0.08, scene_, held)) {
      for (const auto& [poly, pose] : p.pieces) {
        for (const Eigen::Vector3d& v : poly->vertices()) out.push_back(pose * v);
      }
    }
    return out;
  };
  double worst_ratio = 0.0;
  for (int i = 0; i < 20; ++i) {
    const Eigen::VectorXd q_a = randomWithinLimits(arm, rng);
    Eigen::VectorXd q_b = q_a;
    std::normal_distribution<double> n(0.0, 0.05);
    for (int j = 0; j < 6; ++j) q_b[j] += n(rng);
    const double resolution = 0.005;
    const double bound = world_->displacementBound(q_a, q_b, held);
    const int steps = std::max(1, static_cast<int>(std::ceil(bound / resolution)));
    for (int k = 0; k < steps; ++k) {
      const Eigen::VectorXd q0 = q_a + (static_cast<double>(k) / steps) * (q_b - q_a);
      const std::vector<Eigen::Vector3d> p0 = points(q0);
      for (int s = 1; s <= 8; ++s) {
        const Eigen::VectorXd q1 = q_a + ((k + s / 8.0) / steps) * (q_b - q_a);
        const std::vector<Eigen::Vector3d> p1 = points(q1);
        double moved = 0.0;
        for (size_t v = 0; v < p0.size(); ++v) moved = std::max(moved, (p1[v] - p0[v]).norm());
        EXPECT_LE(moved, resolution + 1e-12) << "segment " << i << ", seed " << kSeed + 2;
        worst_ratio = std::max(worst_ratio, moved / resolution);
      }
    }
  }
  // The bound is not absurdly loose either: some point travels a fair share of it.
  EXPECT_GT(worst_ratio, 0.2);
}

TEST_F(Figure1, BadInputIsRejectedWithTheArgumentNamed) {
  Eigen::VectorXd short_q(5);
  short_q.setZero();
  try {
    world_->check(short_q, 0.04);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "q");
  }
  Eigen::VectorXd nan_q = homeOf(scene_);
  nan_q[2] = std::nan("");
  try {
    world_->check(nan_q, 0.04);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "q[2]");
  }
  EXPECT_THROW(world_->check(homeOf(scene_), std::nan("")), InputError);
  EXPECT_THROW(world_->check(homeOf(scene_), 0.04, HeldPart{"table", Pose::Identity()}),
               InputError);
  EXPECT_THROW(world_->check(homeOf(scene_), 0.04, HeldPart{"nope", Pose::Identity()}), InputError);
  CollisionQuery query;
  query.ignore_bodies = {"clutter_1"};  // not modelled: a typo-like mistake is an error
  EXPECT_THROW(world_->check(homeOf(scene_), 0.04, std::nullopt, query), InputError);
  EXPECT_THROW(world_->checkSegment(homeOf(scene_), short_q, 0.04), InputError);
  SegmentQuery bad_resolution;
  bad_resolution.resolution = 0.0;
  EXPECT_THROW(
      world_->checkSegment(homeOf(scene_), homeOf(scene_), 0.04, std::nullopt, bad_resolution),
      InputError);
}

// ---- the UR5 and its SRDF -----------------------------------------------------------------

class Ur5 : public ::testing::Test {
 protected:
  static ArmModelPtr load(const std::string& root, bool with_srdf,
                          const Pose& base = Pose::Identity()) {
    UrdfOptions options;
    options.base_pose = base;
    options.packages["example-robot-data"] = root;
    options.tool_link = "tool0";
    if (with_srdf) options.srdf = root + "/robots/ur_description/srdf/ur5.srdf";
    return ArmModel::loadUrdf(root + "/robots/ur_description/urdf/ur5_robot.urdf", options);
  }
};

TEST_F(Ur5, SrdfPairsAreExcluded) {
  HANDEY_SHARED_DATA_OR_SKIP(root, "robots/example-robot-data");
  const ArmModelPtr with = load(root, true);
  const ArmModelPtr without = load(root, false);
  const Scene empty;
  const CollisionWorld srdf_world(with, Gripper(GripperSpec{}), empty);
  const CollisionWorld plain_world(without, Gripper(GripperSpec{}), empty);

  // The SRDF pairs in our link names, minus adjacent ones (excluded anyway).
  std::set<std::pair<std::string, std::string>> srdf_pairs;
  for (const auto& [a, b] :
       std::vector<std::pair<std::string, std::string>>{{"base_link", "upper_arm_link"},
                                                        {"forearm_link", "wrist_2_link"},
                                                        {"forearm_link", "wrist_3_link"},
                                                        {"wrist_1_link", "wrist_3_link"}}) {
    const int ia = with->linkIndex(a), ib = with->linkIndex(b);
    ASSERT_GE(ia, 0) << a;
    ASSERT_GE(ib, 0) << b;
    srdf_pairs.insert(sorted(with->links()[ia].name, with->links()[ib].name));
  }

  std::mt19937 rng(kSeed + 3);
  CollisionQuery query;
  query.all_pairs = true;
  query.environment = false;
  int touching = 0;
  for (int i = 0; i < 4000 && touching < 5; ++i) {
    Eigen::VectorXd q(6);
    for (int j = 0; j < 6; ++j) q[j] = std::uniform_real_distribution<double>(-M_PI, M_PI)(rng);
    const CollisionReport plain = plain_world.check(q, 0.04, std::nullopt, query);
    std::set<std::pair<std::string, std::string>> srdf_hits;
    for (const auto& pair : sortedPairs(plain)) {
      if (srdf_pairs.count(pair)) srdf_hits.insert(pair);
    }
    if (srdf_hits.empty()) continue;
    ++touching;
    // The pair does touch (mesh-only brute force)...
    const BruteForce truth = bruteForce(plain_world, empty, q, 0.04, std::nullopt, false);
    for (const auto& pair : srdf_hits) EXPECT_TRUE(truth.colliding.count(pair));
    // ...yet with the SRDF it is not reported, while every other pair still is.
    const CollisionReport with_srdf = srdf_world.check(q, 0.04, std::nullopt, query);
    std::set<std::pair<std::string, std::string>> expected;
    for (const auto& pair : sortedPairs(plain)) {
      if (!srdf_pairs.count(pair)) expected.insert(pair);
    }
    EXPECT_EQ(sortedPairs(with_srdf), expected) << "sample " << i << ", seed " << kSeed + 3;
    for (const auto& pair : srdf_pairs) {
      EXPECT_TRUE(srdf_world.isDisabled(pair.first, pair.second));
    }
  }
  EXPECT_GT(touching, 0) << "no configuration of the sample touches an SRDF pair";
}

TEST_F(Ur5, ConvexHullOptionIsConservative) {
  HANDEY_SHARED_DATA_OR_SKIP(root, "robots/example-robot-data");
  // Standing on the pedestal of the bundled workcell.
  const ArmModelPtr arm = load(root, true, Pose(Eigen::Translation3d(0.0, 0.0, 0.101)));
  Scene scene = figure1();
  CollisionWorldOptions hulls;
  hulls.link_convex_hulls = true;
  const CollisionWorld exact(arm, Gripper(scene.gripper), scene);
  const CollisionWorld hulled(arm, Gripper(scene.gripper), scene, hulls);
  std::mt19937 rng(kSeed + 4);
  int exact_hits = 0, extra = 0;
  for (int i = 0; i < 1500; ++i) {
    Eigen::VectorXd q(6);
    for (int j = 0; j < 6; ++j) q[j] = std::uniform_real_distribution<double>(-M_PI, M_PI)(rng);
    const bool e = exact.check(q, 0.04).collision;
    const bool h = hulled.check(q, 0.04).collision;
    exact_hits += e;
    extra += h && !e;
    EXPECT_TRUE(!e || h) << "sample " << i << ", seed " << kSeed + 4;
  }
  EXPECT_GT(exact_hits, 0);
  EXPECT_GT(extra, 0);  // the hulls are bigger: they do change some answers
}

TEST_F(Figure1, WithoutGripperTheJawsNeverCollideAndCallerPairsAreSkipped) {
  const Eigen::VectorXd q = graspA();
  // Closed jaws go through A with the gripper...
  ASSERT_TRUE(world_->check(q, 0.0).collision);
  // ...and nothing collides without it.
  CollisionWorldOptions no_gripper;
  no_gripper.with_gripper = false;
  const CollisionWorld bare = makeCollisionWorld(scene_, no_gripper);
  CollisionQuery all;
  all.all_pairs = true;
  EXPECT_FALSE(bare.check(q, 0.0, std::nullopt, all).collision);

  // The arm folded into the table: every (link, table) pair the caller allows disappears.
  Eigen::VectorXd folded(6);
  folded << 0.0, -0.7853981633974483, -1.5707963267948966, 0.0, 0.0, 0.0;
  const CollisionReport before = world_->check(folded, 0.08, std::nullopt, all);
  ASSERT_TRUE(before.collision);
  CollisionWorldOptions allowed;
  for (const auto& [a, b] : before.pairs) {
    if (b == "table" && linkIndexByName(world_->arm(), a) >= 0)
      allowed.disabled_pairs.push_back({b, a});
  }
  ASSERT_FALSE(allowed.disabled_pairs.empty());
  const CollisionWorld relaxed = makeCollisionWorld(scene_, allowed);
  for (const auto& [a, b] : relaxed.check(folded, 0.08, std::nullopt, all).pairs) {
    EXPECT_FALSE(b == "table" && linkIndexByName(world_->arm(), a) >= 0) << a << "/" << b;
  }
  EXPECT_TRUE(
      relaxed.isDisabled(allowed.disabled_pairs[0].first, allowed.disabled_pairs[0].second));
}

}  // namespace
}  // namespace handey
