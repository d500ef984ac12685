#pragma once
// The contract the planning stages share: how a caller says when a stage must stop (a
// deadline and a cancel token, kept apart as OMPL's termination conditions are), the one
// status a stage ends with (a solution, none, out of time, cancelled: the last two are not
// "no solution"), and the exception for a broken contract, a programming error that is not the
// user's input (InputError always names a file or an option).

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>

namespace handey {

enum class StageStatus {
  Ok,          ///< the stage produced its result
  NoSolution,  ///< valid input, and there is none (the reasons say why)
  Timeout,     ///< the deadline passed first
  Cancelled,   ///< the cancel token was raised
};
/// "ok", "no_solution", "timeout", "cancelled".
const char* toString(StageStatus status);

/// When a stage must stop. Copies share the token; a default one never stops.
class StopCondition {
 public:
  using Clock = std::chrono::steady_clock;
  StopCondition() = default;
  explicit StopCondition(Clock::time_point deadline, const std::atomic<bool>* cancel = nullptr)
      : deadline_(deadline), cancel_(cancel) {}
  /// `seconds` from now (<= 0 or not finite: no deadline), and the token if given.
  static StopCondition after(double seconds, const std::atomic<bool>* cancel = nullptr);

  bool cancelled() const { return cancel_ != nullptr && cancel_->load(); }
  bool expired() const {
    return deadline_ != Clock::time_point::max() && Clock::now() >= deadline_;
  }
  bool stopNow() const { return cancelled() || expired(); }
  /// Cancelled (first: the operator's word), Timeout, or Ok while neither.
  StageStatus status() const;
  bool hasDeadline() const { return deadline_ != Clock::time_point::max(); }
  /// Seconds left (infinite without deadline, 0 once passed).
  double remainingSeconds() const;
  /// The same token with a deadline no later than `seconds` from now: a sub-stage's budget
  /// inside its caller's.
  StopCondition within(double seconds) const;

 private:
  Clock::time_point deadline_ = Clock::time_point::max();
  const std::atomic<bool>* cancel_ = nullptr;
};

/// A caller broke a function's contract (a null model, a proxy of another world): a bug to
/// fix, reported as an internal error, never as bad input.
class ContractViolation : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

}  // namespace handey

/// Throws ContractViolation naming the function when `cond` is false.
#define HANDEY_REQUIRE(cond, message)                                              \
  do {                                                                             \
    if (!(cond)) {                                                                 \
      throw ::handey::ContractViolation(std::string(__func__) + ": " + (message)); \
    }                                                                              \
  } while (0)
