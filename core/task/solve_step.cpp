#include "core/task/solve_step.hpp"

#include "core/common/error.hpp"

namespace handey {

SolveReport solveStep(const Scene& scene, const Task& task, int index, bool check_contact) {
  const std::string step_field = "steps[" + std::to_string(index) + "]";
  if (index < 0 || index >= static_cast<int>(task.steps.size())) {
    throw InputError(task.source, "--step",
                     "step " + std::to_string(index) + " does not exist (the task has " +
                         std::to_string(task.steps.size()) + " step(s))");
  }
  const TaskStep& step = task.steps[index];
  if (step.relations.size() > kMaxStepRelations) {
    // A task made in memory (the window, a partial request) meets the file's limit here.
    throw InputError(task.source, step_field + ".relations",
                     "has " + std::to_string(step.relations.size()) +
                         " relations, more than the limit of " + std::to_string(kMaxStepRelations));
  }
  const Body* a = scene.findBody(step.place);
  if (!a) {
    throw InputError(task.source, step_field + ".place",
                     "unknown part '" + step.place + "' (not a body of " + scene.source + ")");
  }
  if (a->role != BodyRole::Part) {
    throw InputError(task.source, step_field + ".place",
                     "'" + step.place + "' is " + (a->role == BodyRole::Obstacle ? "an " : "") +
                         toString(a->role) + ", only parts can be placed");
  }
  const Body* b = scene.findBody(step.on);
  if (!b) {
    throw InputError(task.source, step_field + ".on",
                     "unknown body '" + step.on + "' (not a body of " + scene.source + ")");
  }
  if (b->role == BodyRole::Clutter) {
    throw InputError(task.source, step_field + ".on",
                     "'" + step.on + "' is clutter, unknown to the planner: it cannot be B");
  }
  SolveRequest request;
  request.part_a = a->geometry.get();
  request.part_b = b->geometry.get();
  request.name_a = a->name;
  request.name_b = b->name;
  request.relations = step.relations;
  for (size_t i = 0; i < request.relations.size(); ++i) {
    request.relations[i].origin = task.source + ": " + step_field;
  }
  request.reference = step.reference ? *step.reference : Pose(b->pose.inverse() * a->pose);
  request.b_world = b->pose;
  request.check_contact = check_contact;
  a->geometry->requireClosed(step_field + ".place");
  b->geometry->requireClosed(step_field + ".on");
  return solveRelations(request);
}

}  // namespace handey
