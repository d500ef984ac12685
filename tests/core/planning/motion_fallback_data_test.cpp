// The fallback of planMotion on a MotionBenchMaker UR5 cage problem (../shared/data/motion/
// mbm_ur5): the 3+3 planner's wrist box cannot pass the cage's slots, the fallback (SBL with a
// short range) finds the way in, and its path is free under a dense independent re-check.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "bench/mbm_import.hpp"
#include "core/common/error.hpp"
#include "core/planning/motion_planner.hpp"
#include "tests/support/motion_checks.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

class MotionFallback : public ::testing::Test {
 protected:
  void SetUp() override {
    HANDEY_SHARED_DATA_OR_SKIP(archive, "motion/mbm_ur5/problems.tar.bz2");
    const std::string dir = std::filesystem::path(archive).parent_path().string();
    for (const MbmProblemRef& ref : listMbmProblems(dir)) {
      if (ref.scenario == "cage_ur5" && ref.index == 1) problem_ = loadMbmProblem(ref, dir);
    }
    ASSERT_EQ(problem_.ref.scenario, "cage_ur5");
  }
  MbmProblem problem_;
};

TEST_F(MotionFallback, SblFindsTheWayIntoTheCageWhereTheWristBoxDoesNotPass) {
  const CollisionWorld world = makeMbmWorld(problem_);
  // A generous limit: the planners stop at their first solution, so the run is seeded and
  // reproducible rather than cut short by the clock.
  const MotionRequest request = problem_.request(30.0);
  const PlannedMotion m = planMotion(world, request);
  ASSERT_TRUE(m.result.solved()) << m.result.stage.reason;
  ASSERT_EQ(m.attempts.size(), 2u);
  EXPECT_EQ(m.attempts[0].planner, "handey");
  EXPECT_FALSE(m.attempts[0].solved());
  EXPECT_NE(m.attempts[0].stage.reason.find("wrist-box model"), std::string::npos)
      << m.attempts[0].stage.reason;
  EXPECT_EQ(m.result.planner, "ompl:SBL");
  test::expectDenselyFree(world, request, m.result.path);
  EXPECT_GT(m.duration_s(), 0.0);

  // Seeded: the same path again.
  const PlannedMotion again = planMotion(world, request);
  ASSERT_TRUE(again.result.solved());
  ASSERT_EQ(again.result.path.size(), m.result.path.size());
  for (size_t k = 0; k < m.result.path.size(); ++k) {
    EXPECT_EQ(again.result.path[k], m.result.path[k]) << "waypoint " << k;
  }
}

TEST_F(MotionFallback, ABadFallbackRangeNamesTheField) {
  const CollisionWorld world = makeMbmWorld(problem_);
  MotionOptions options;
  options.fallback_range = -1.0;
  test::expectError([&] { planMotion(world, problem_.request(), options); }, "", "fallback_range",
                    "positive");
}

}  // namespace
}  // namespace handey
