// The stage contract's stop condition and its contract-violation exception.
#include "core/common/contract.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

namespace handey {
namespace {

TEST(StopCondition, ADefaultOneNeverStops) {
  const StopCondition stop;
  EXPECT_FALSE(stop.stopNow());
  EXPECT_FALSE(stop.hasDeadline());
  EXPECT_TRUE(std::isinf(stop.remainingSeconds()));
  EXPECT_EQ(stop.status(), StageStatus::Ok);
  EXPECT_FALSE(StopCondition::after(0.0).hasDeadline()) << "0 s: no deadline";
  EXPECT_FALSE(StopCondition::after(NAN).hasDeadline());
}

TEST(StopCondition, ThePassedDeadlineIsATimeoutAndTheTokenACancelFirst) {
  std::atomic<bool> cancel{false};
  const StopCondition stop = StopCondition::after(0.01, &cancel);
  EXPECT_TRUE(stop.hasDeadline());
  EXPECT_EQ(stop.status(), StageStatus::Ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_TRUE(stop.expired());
  EXPECT_EQ(stop.status(), StageStatus::Timeout);
  EXPECT_EQ(stop.remainingSeconds(), 0.0);
  cancel = true;  // the operator's word comes first
  EXPECT_EQ(stop.status(), StageStatus::Cancelled);
  EXPECT_STREQ(toString(StageStatus::Timeout), "timeout");
  EXPECT_STREQ(toString(StageStatus::NoSolution), "no_solution");
}

TEST(StopCondition, ASubStagesBudgetStaysInsideItsCallers) {
  std::atomic<bool> cancel{false};
  const StopCondition outer = StopCondition::after(10.0, &cancel);
  const StopCondition inner = outer.within(0.5);
  EXPECT_LE(inner.remainingSeconds(), 0.5);
  EXPECT_LE(outer.within(100.0).remainingSeconds(), 10.0) << "never later than the caller's";
  cancel = true;
  EXPECT_TRUE(inner.cancelled()) << "the token is shared";
}

TEST(ContractViolation, IsALogicErrorNamingTheFunction) {
  const auto broken = [] { HANDEY_REQUIRE(1 + 1 == 3, "arithmetic broke"); };
  try {
    broken();
    FAIL() << "no ContractViolation";
  } catch (const ContractViolation& e) {
    EXPECT_NE(std::string(e.what()).find("arithmetic broke"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("operator()"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace handey
