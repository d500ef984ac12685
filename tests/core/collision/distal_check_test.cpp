// What the 3+3 planner's approximate arm is built from in the collision world: the objects
// beyond a link, the corners that enclose them, the self check of the pairs that depend only on
// the wrist, and the pieces (links and attached boxes) checked under the caller's tables.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <random>
#include <set>

#include "core/collision/collision_pieces.hpp"
#include "core/collision/collision_world.hpp"
#include "core/common/contract.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/arm_configs.hpp"
#include "tests/support/figure1_world.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::homeOf;
using test::randomWithinLimits;

constexpr unsigned kSeed = 20240717;
constexpr int kWristLink = 3;  // links()[3] carries the box

using DistalFigure1 = test::Figure1World;

TEST_F(DistalFigure1, DistalObjectsAreTheLinksBeyondTheGripperAndTheHeldPart) {
  const std::vector<std::string> names = world_->distalObjects(kWristLink, held_);
  const auto& links = world_->arm().links();
  for (size_t k = kWristLink + 1; k < links.size(); ++k) {
    if (links[k].collision.empty()) continue;
    EXPECT_NE(std::find(names.begin(), names.end(), links[k].name), names.end()) << links[k].name;
  }
  for (const char* box : Gripper::kBoxNames) {
    EXPECT_NE(std::find(names.begin(), names.end(), box), names.end()) << box;
  }
  EXPECT_EQ(names.back(), "A");
  for (int k = 0; k <= kWristLink; ++k) {
    EXPECT_EQ(std::find(names.begin(), names.end(), links[k].name), names.end());
  }
}

TEST_F(DistalFigure1, DistalCornersEncloseEveryVertexOfTheWristHandAndPart) {
  std::mt19937 rng(kSeed);
  const ArmModel& arm = world_->arm();
  for (int trial = 0; trial < 30; ++trial) {
    const Eigen::VectorXd q = randomWithinLimits(arm, rng);
    const double opening = std::uniform_real_distribution<double>(0.0, 0.08)(rng);
    std::vector<Eigen::Vector3d> corners;
    world_->distalCorners(q, kWristLink, opening, held_, corners);
    Eigen::AlignedBox3d box;
    for (const Eigen::Vector3d& c : corners) box.extend(c);
    box.extend(box.min() - Eigen::Vector3d::Constant(1e-9));
    box.extend(box.max() + Eigen::Vector3d::Constant(1e-9));
    const std::vector<Pose> poses = arm.linkPoses(q);
    const Pose to3 = poses[kWristLink].inverse();
    for (size_t k = kWristLink + 1; k < arm.links().size(); ++k) {
      for (const LinkGeometry& g : arm.links()[k].collision) {
        for (const Eigen::Vector3d& v : g.shape->vertices()) {
          ASSERT_TRUE(box.contains(to3 * poses[k] * g.origin * v)) << arm.links()[k].name;
        }
      }
    }
    const Pose tool = to3 * arm.toolPose(q);
    for (const GripperBox& b : world_->gripper().boxes(opening)) {
      const Eigen::Vector3d h = 0.5 * b.size;
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d corner((c & 1) ? h.x() : -h.x(), (c & 2) ? h.y() : -h.y(),
                                     (c & 4) ? h.z() : -h.z());
        ASSERT_TRUE(box.contains(tool * world_->gripper().mountPose() * b.pose * corner)) << b.name;
      }
    }
    for (const Eigen::Vector3d& v : scene_.body("A").geometry->vertices()) {
      ASSERT_TRUE(box.contains(tool * held_.in_tool * v)) << "held part";
    }
  }
}

TEST_F(DistalFigure1, DistalSelfCheckSeesOnlyThePairsOfTheWrist) {
  // Random configurations: the distal self check (at a point, a zero-length segment) collides
  // exactly when the full self check has a pair among link 3 and the distal objects.
  std::mt19937 rng(kSeed + 3);
  const ArmModel& arm = world_->arm();
  std::set<std::string> distal;
  for (const std::string& n : world_->distalObjects(kWristLink, held_)) distal.insert(n);
  distal.insert(arm.links()[kWristLink].name);
  CollisionQuery self;
  self.environment = false;
  self.all_pairs = true;
  int wrist_hits = 0, other_hits = 0;
  std::uniform_real_distribution<double> offset(-0.15, 0.15);
  for (int trial = 0; trial < 400; ++trial) {
    const Eigen::VectorXd q = randomWithinLimits(arm, rng);
    // The part held at random offsets from the grip point: some reach the wrist or forearm.
    const HeldPart held{
        "A", held_.in_tool * Pose(Eigen::Translation3d(offset(rng), offset(rng), offset(rng)))};
    const CollisionReport full = world_->check(q, 0.04, held, self);
    bool wrist_pair = false, other_pair = false;
    for (const auto& [a, b] : full.pairs) {
      (distal.count(a) && distal.count(b) ? wrist_pair : other_pair) = true;
    }
    const SegmentReport distal_check = world_->checkDistalSelfSegment(q, q, kWristLink, 0.04, held);
    EXPECT_EQ(distal_check.collision, wrist_pair) << "trial " << trial;
    if (distal_check.collision) {
      const auto& [a, b] = distal_check.report.pairs.front();
      EXPECT_TRUE(distal.count(a) && distal.count(b)) << a << "/" << b;
    }
    wrist_hits += wrist_pair;
    other_hits += other_pair && !wrist_pair;
  }
  EXPECT_GT(wrist_hits, 0);
  EXPECT_GT(other_hits, 0);
}

TEST_F(DistalFigure1, TheModelViewShowsTheWorldsNamesAndPairs) {
  const CollisionModelView model(*world_);
  EXPECT_EQ(model.linkCount(), static_cast<int>(world_->arm().links().size()));
  EXPECT_EQ(model.objectCount(), model.linkCount() + 4);
  EXPECT_EQ(model.bodyCount(), static_cast<int>(world_->bodyNames().size()) + 1);  // + sensed
  for (const auto& [a, b] : model.selfPairs()) {
    EXPECT_FALSE(world_->isDisabled(model.objectName(a), model.objectName(b)))
        << model.objectName(a) << "/" << model.objectName(b);
  }
  bool found = false;
  for (int p = 0; p < model.partCount(); ++p) {
    if (model.partName(p) != "A") continue;
    found = true;
    EXPECT_EQ(world_->bodyNames()[static_cast<size_t>(model.partBody(p))], "A");
  }
  EXPECT_TRUE(found);
}

TEST_F(DistalFigure1, PiecesAreCheckedUnderTheTablesTheyAreGiven) {
  const CollisionModelView model(*world_);
  const size_t slots = kWristLink + 2;  // links 0..3 and one box
  const auto bodies = static_cast<size_t>(model.bodyCount());
  AttachedBox pole;
  pole.name = "pole";
  pole.link = kWristLink;
  pole.size = Eigen::Vector3d(3.0, 3.0, 3.0);  // reaches the table or the ceiling at home
  CollisionPieces::Tables tables;
  tables.environment.assign(slots * bodies, 0);
  tables.bodies_out.assign(bodies, 0);
  const Eigen::VectorXd home = homeOf(scene_);
  EXPECT_FALSE(
      CollisionPieces::make(*world_, kWristLink, {pole}, tables)->check(*world_, home).collision);
  for (size_t s = 0; s < bodies; ++s) tables.environment[(slots - 1) * bodies + s] = 1;
  const CollisionPiecesPtr pieces = CollisionPieces::make(*world_, kWristLink, {pole}, tables);
  const CollisionReport hit = pieces->check(*world_, home);
  ASSERT_TRUE(hit.collision);
  EXPECT_EQ(hit.pairs.front().first, "pole");
  // A copy of the world takes the pieces; a world built apart, or tables of the wrong size,
  // break the contract.
  const CollisionWorld copy = *world_;
  EXPECT_TRUE(pieces->check(copy, home).collision);
  const CollisionWorld apart = makeCollisionWorld(scene_);
  EXPECT_THROW(pieces->check(apart, home), ContractViolation);
  tables.bodies_out.pop_back();
  EXPECT_THROW(CollisionPieces::make(*world_, kWristLink, {pole}, tables), ContractViolation);
}

}  // namespace
}  // namespace handey
