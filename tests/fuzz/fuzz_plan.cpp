// Fuzz target: the plan reader (parsePlan, "handey-plan/1"). A plan that reads must also give
// its approval digest (planDigest), write (planToJson) and read back.

#include <string>

#include "core/task/plan.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  const std::string text = fuzz::asText(data, size);
  Plan plan;
  if (!fuzz::readsOrRefuses("parsePlan", [&] { plan = parsePlan(text, "fuzz.plan.json"); })) {
    return 0;
  }
  std::string written;
  fuzz::mustSucceed("planDigest of a plan that was read", [&] { planDigest(plan); });
  fuzz::mustSucceed("planToJson of a plan that was read", [&] { written = planToJson(plan); });
  fuzz::mustSucceed("parsePlan of what planToJson wrote",
                    [&] { parsePlan(written, "fuzz.plan.json"); });
  return 0;
}
