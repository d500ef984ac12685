#include "core/common/contract.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace handey {

const char* toString(StageStatus status) {
  switch (status) {
    case StageStatus::Ok:
      return "ok";
    case StageStatus::NoSolution:
      return "no_solution";
    case StageStatus::Timeout:
      return "timeout";
    case StageStatus::Cancelled:
      return "cancelled";
  }
  return "ok";
}

void StageTiming::add(std::string_view phase, double ms) {
  for (auto& [name, value] : phases_ms) {
    if (name == phase) {
      value += ms;
      return;
    }
  }
  phases_ms.emplace_back(std::string(phase), ms);
}

double StageTiming::phase(std::string_view phase) const {
  for (const auto& [name, value] : phases_ms)
    if (name == phase) return value;
  return 0.0;
}

StopCondition StopCondition::after(double seconds, const std::atomic<bool>* cancel) {
  if (!(seconds > 0.0) || !std::isfinite(seconds))
    return StopCondition(Clock::time_point::max(), cancel);
  return StopCondition(Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(seconds)),
                       cancel);
}

StageStatus StopCondition::status() const {
  if (cancelled()) return StageStatus::Cancelled;
  if (expired()) return StageStatus::Timeout;
  return StageStatus::Ok;
}

double StopCondition::remainingSeconds() const {
  if (!hasDeadline()) return std::numeric_limits<double>::infinity();
  const double left = std::chrono::duration<double>(deadline_ - Clock::now()).count();
  return left > 0.0 ? left : 0.0;
}

StopCondition StopCondition::within(double seconds) const {
  const StopCondition inner = after(seconds, cancel_);
  return StopCondition(std::min(deadline_, inner.deadline_), cancel_);
}

}  // namespace handey
