// handey-cli solve: where must A go? The relations of a task step solved against the scene.

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {
namespace {

Json solveReportJson(const SolveReport& report, const TaskStep& step) {
  Json free_dof = Json::array();
  for (const FreeDof& d : report.free_dof) {
    Json j = {{"kind", d.kind == FreeDof::Kind::Translation ? "translation" : "rotation"},
              {"axis", toJson(d.axis)},
              {"chosen", d.chosen}};
    if (d.kind == FreeDof::Kind::Rotation) j["point"] = toJson(d.point);
    free_dof.push_back(std::move(j));
  }
  Json residuals = Json::array();
  Json relations = Json::array();
  for (size_t i = 0; i < report.residuals.size(); ++i) {
    residuals.push_back({{"relation", i},
                         {"angle", report.residuals[i].angle},
                         {"distance", report.residuals[i].distance}});
    relations.push_back(
        describe(step.relations[i], step.place, step.on, report.face_a[i], report.face_b[i]));
  }
  Json conflicts = Json::array();
  for (int i : report.conflicts) {
    conflicts.push_back({{"relation", i}, {"text", relations[i]}});
  }
  Json alternatives = Json::array();
  for (const Pose& p : report.alternatives) alternatives.push_back(poseToJson(p));
  Json j = {{"status", toString(report.status)},
            {"place", step.place},
            {"on", step.on},
            {"relations", std::move(relations)},
            {"pose_rel", poseToJson(report.pose_rel)},
            {"pose_world", poseToJson(report.pose_world)},
            {"free_dof", std::move(free_dof)},
            {"residuals", std::move(residuals)},
            {"conflicts", std::move(conflicts)},
            {"alternatives", std::move(alternatives)},
            {"warnings", report.warnings},
            {"time_ms", report.stage.timing.total_ms}};
  if (!report.conflict_reason.empty()) j["conflict_reason"] = report.conflict_reason;
  return j;
}

}  // namespace

Outcome runSolve(const Args& args, std::ostream& err) {
  const Scene scene = loadScene(args.require("scene"));
  const Task task = loadTask(args.require("task"));
  const double step_value = args.number("step", 0.0);
  const int step = static_cast<int>(step_value);
  if (step != step_value) throw InputError("", "--step", "must be a whole number");
  const SolveReport report = solveStep(scene, task, step);
  Json j = solveReportJson(report, task.steps[step]);
  j["step"] = step;
  switch (report.status) {
    case SolveReport::Status::Ok:
      err << "handey-cli solve: " << task.steps[step].place << " fully determined\n";
      break;
    case SolveReport::Status::Underconstrained:
      err << "handey-cli solve: " << report.free_dof.size()
          << " degree(s) of freedom left, resolved nearest the reference\n";
      break;
    case SolveReport::Status::Inconsistent:
      err << "handey-cli solve: the relations conflict: " << report.conflict_reason << "\n";
      break;
  }
  for (const auto& w : report.warnings) err << "warning: " << w << "\n";
  return {std::move(j), report.status == SolveReport::Status::Inconsistent ? 1 : 0};
}

}  // namespace handey::cli
