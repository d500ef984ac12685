// Fuzz target: the task reader (parseTask, "handey-task/1"). A task that reads must also write
// (taskToJson) and read back.

#include <string>

#include "core/task/task.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  const std::string text = fuzz::asText(data, size);
  Task task;
  if (!fuzz::readsOrRefuses("parseTask", [&] { task = parseTask(text, "fuzz.task.json"); })) {
    return 0;
  }
  std::string written;
  fuzz::mustSucceed("taskToJson of a task that was read", [&] { written = taskToJson(task); });
  fuzz::mustSucceed("parseTask of what taskToJson wrote",
                    [&] { parseTask(written, "fuzz.task.json"); });
  return 0;
}
