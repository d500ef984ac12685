#pragma once
// The interpreter (paper section 3, "typical sequence"): each step of a task, PLACE A ON B with
// relations, becomes robot operations. Where A goes (relations); a depth map and where A is
// (range finder, localizer); grasps that permit the assembly (back-projection), tried in order:
// gross motion to the V-area, approach in the grasp plane among unmodelled clutter, close,
// affix, lift; gross motion above the goal, insert, open, unfix, retreat. When no grasp works,
// a regrasp through the regrasp area. The result is a Plan (core/task/plan.hpp).

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "core/cell/workcell.hpp"
#include "core/perception/depth_map.hpp"
#include "core/planning/regrasp_planner.hpp"
#include "core/task/plan.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"

namespace handey {

struct InterpreterOptions {
  std::uint64_t seed = 1;  ///< depth-map noise, localization, motion planning
  /// Grasps tried per step, best first, before a regrasp is planned.
  int grasp_tries = kGraspTries;
  /// The depth map of the first step (e.g. a file); without it the range finder is simulated
  /// on the world as it is (clutter included). Later steps always simulate.
  std::optional<DepthMap> depth;
  double motion_time_limit_s = 1.0;  ///< per gross motion
  double lift = 0.03;                ///< straight up after a pick (m)
  double pre_distance = 0.05;        ///< above the goal / a put-down, and back along a pick (m)
  /// Graphs of the regrasp planner, reused across calls; null: a graph per call.
  RegraspCache* regrasp_cache = nullptr;
  /// Called when a stage starts ("relations", "sense", "locate", "occupancy", "grasps", "motion",
  /// "regrasp", "validate") with the task step.
  std::function<void(const std::string& stage, int step)> progress;
  /// The caller's stop: its cancel token (set from any thread) and deadline. Every stage is
  /// handed it (a search stops inside, not only between stages), and a plan it stops fails
  /// with failed_stage "cancelled" or "timeout", apart from a task without solution.
  StopCondition stop;
  /// The whole plan's budget (s, wall clock, from the call; 0: none), within `stop`.
  double time_limit_s = 0.0;
};

/// Plans every step of the task in order, each from the world the previous one leaves. A
/// plan that cannot be made is a Plan with status Failed, the stage, the reason and every
/// rejected candidate. `scene_path` and `task_path` are recorded in the plan. Throws
/// InputError for bad input: a task naming a missing part, an empty task, a step whose
/// relations are inconsistent (field "steps[K].relations").
Plan planTask(const Scene& scene, const Task& task, const InterpreterOptions& options = {},
              const std::string& scene_path = "", const std::string& task_path = "");
/// The same in a workcell model already built (the window's, a benchmark's): the arm, the
/// collision worlds and the localizers are the model's; each step plans in a copy of its
/// worlds with the bodies moved as the earlier steps left them.
Plan planTask(const WorkcellPtr& model, const Task& task, const InterpreterOptions& options = {},
              const std::string& scene_path = "", const std::string& task_path = "");
/// The same from `world`, a state of the model (the operator's world after an execution); a
/// world that does not fit the model gets one of its own.
Plan planTask(const WorkcellPtr& model, const Scene& world, const Task& task,
              const InterpreterOptions& options = {}, const std::string& scene_path = "",
              const std::string& task_path = "");

}  // namespace handey
