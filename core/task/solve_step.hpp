#pragma once
// The first stage of the interpreter: where must A go? Solves a task step's relations
// against the scene (A's and B's models and poses).

#include <string>

#include "core/relations/relation_solver.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// Solves step `index` of `task` in `scene`. Throws InputError naming the task file, the step
/// and the field for an unknown part, a body that cannot be placed (not a part), clutter as
/// B, and bad features; an inconsistent set of relations is a report, not an error.
SolveReport solveStep(const Scene& scene, const Task& task, int index, bool check_contact = true);

}  // namespace handey
