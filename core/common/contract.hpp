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
#include <string_view>
#include <utility>
#include <vector>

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

/// A candidate a stage turned down, and why: the same shape in every stage's report and in a
/// failed plan.
struct Rejection {
  std::string stage;      ///< "grasp", "approach", "motion", "regrasp"...
  std::string candidate;  ///< e.g. "grasp 7"
  std::string reason;     ///< e.g. "blocks the assembly (collides with B)"
};

/// Where a stage's time went, in milliseconds: the whole and its named phases, in the order
/// they first ran. The one spelling of timing in every report.
struct StageTiming {
  double total_ms = 0.0;
  std::vector<std::pair<std::string, double>> phases_ms;
  /// Adds `ms` to the phase (a new phase goes last).
  void add(std::string_view phase, double ms);
  /// 0 for a phase that did not run.
  double phase(std::string_view phase) const;
};

/// What every stage reports beside its own result: the shared status, one line of why when it
/// is not Ok, the candidates it turned down, and its timing.
struct StageReport {
  StageStatus status = StageStatus::NoSolution;
  std::string reason;
  std::vector<Rejection> rejections;
  StageTiming timing;
  bool ok() const { return status == StageStatus::Ok; }
  /// Sets the status and the reason together.
  void finish(StageStatus s, std::string why = {}) {
    status = s;
    reason = std::move(why);
  }
};

/// Milliseconds since `start`, the unit of StageTiming.
inline double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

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
