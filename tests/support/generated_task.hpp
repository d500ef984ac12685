#pragma once
// One task of the generated benchmark (bench plan --generate 120 --seed S), for tests that pin a
// case found there. The UR5 and ABB cells need ../shared/data: nothing when it is absent.

#include <optional>
#include <string>

#include "core/task/task_generator.hpp"
#include "tests/support/test_support.hpp"

namespace handey::test {

inline bool generatorArmsPresent() {
  return !sharedDataPath("robots/example-robot-data").empty() &&
         !sharedDataPath("robots/abb_irb120_support").empty();
}

/// Task `index` of seed `seed` with 120 tasks and the three arms, as the benchmark makes it;
/// nothing without the external arms.
inline std::optional<GeneratedTask> generatedTask(long long seed, int index) {
  if (!generatorArmsPresent()) return std::nullopt;
  TaskGeneratorOptions o;
  o.count = 120;
  o.seed = seed;
  o.models_dir = modelPath("");
  o.shared_data_dir = std::string(HANDEY_SHARED_DATA_DIR);
  return TaskGenerator(o).generate(index);
}

}  // namespace handey::test
