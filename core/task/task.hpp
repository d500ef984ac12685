#pragma once
// A task: the operator's statement of the next assembly steps, "place A on B" with the
// relations that fix where A goes (file format "handey-task/1", *.task.json).

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/relations/relation.hpp"

namespace handey {

struct TaskStep {
  std::string place;  ///< the part to move (A)
  std::string on;     ///< the sub-assembly it goes on (B)
  std::vector<Relation> relations;
  /// Pose of A in B's frame that free degrees of freedom stay nearest (default: A's
  /// current pose relative to B).
  std::optional<Pose> reference;
};

/// A task has at most this many steps, a step at most this many relations (a real step has a
/// handful: the relation solver's cost grows with the square of their number; at the limit
/// `solve` takes 0.2 s and 75 MB).
inline constexpr std::size_t kMaxTaskSteps = 100;
inline constexpr std::size_t kMaxStepRelations = 1000;

struct Task {
  std::string source;  ///< file it came from, for messages
  std::string name;    ///< optional
  std::vector<TaskStep> steps;
};

/// Reads a task file. Throws InputError naming the file and the field ("steps[0].relations[1].a")
/// for malformed JSON, unknown keys, unknown relation types or senses, a feature that is
/// neither a face index nor a point and normal, a relation between a part and itself.
Task loadTask(const std::string& path);
Task parseTask(const std::string& json_text, const std::string& path);
std::string taskToJson(const Task& task);
void saveTask(const Task& task, const std::string& path);

}  // namespace handey
