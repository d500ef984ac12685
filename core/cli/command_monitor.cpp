// handey-cli monitor: replays a teleoperation log through the monitor the workstation's
// monitoring mode uses, and prints the alarm timeline as JSON lines.

#include <cmath>

#include "core/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/exec/monitor.hpp"
#include "core/perception/depth_io.hpp"
#include "core/perception/occupancy.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

Outcome runMonitor(const Args& args, std::ostream& err) {
  Scene scene = loadScene(args.require("scene"));
  const Task task = loadTask(args.require("task"));
  const std::string& log_path = args.require("teleop");
  MonitorOptions options;
  options.clearance_threshold = args.number("clearance", options.clearance_threshold);
  if (!(options.clearance_threshold > 0)) {
    throw InputError("", "--clearance", "must be a positive distance in metres");
  }
  options.seed = static_cast<std::uint64_t>(args.number("seed", 1));
  const int dof = loadSceneArm(scene, /*load_meshes=*/false)->dof();
  const std::vector<TeleopSample> samples = readTeleopLog(log_path, dof);
  // What the range finder sees of the clutter counts for the clearance and collision alarms.
  std::vector<std::string> parts;
  for (const TaskStep& s : task.steps) parts.push_back(s.place);
  if (args.has("depth") || args.has("camera")) {
    const DepthMap map = readDepthPng(args.require("depth"), args.require("camera"));
    scene.sensed = senseOccupancy(scene, options.seed, parts, &map);
  } else {
    scene.sensed = senseOccupancy(scene, options.seed, parts);
  }
  Monitor monitor(scene, task, options);
  Json lines = Json::array();
  int raised = 0;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    std::vector<AlarmEvent> events;
    try {
      events = monitor.update(samples[k]);
    } catch (const InputError& e) {
      throw InputError(log_path + ", sample " + std::to_string(k + 1), e.field(), e.detail());
    }
    for (const AlarmEvent& e : events) {
      raised += e.type == AlarmEvent::Type::Raised;
      const auto rounded = [](double t) { return std::round(t * 1e6) / 1e6; };
      lines.push_back(Json{{"time", rounded(e.time)},
                           {"event", e.type == AlarmEvent::Type::Raised ? "raised" : "cleared"},
                           {"alarm", toString(e.alarm.kind)},
                           {"severity", toString(e.alarm.severity)},
                           {"subject", e.alarm.subject},
                           {"message", e.alarm.message},
                           {"raised_at", rounded(e.alarm.raised_at)}});
    }
  }
  const MonitorStats& stats = monitor.stats();
  err << "handey-cli monitor: " << samples.size() << " samples, " << raised << " alarm(s) raised, "
      << monitor.active().size() << " active at the end; " << scene.sensed.boxes.size()
      << " boxes of what the range finder saw; " << stats.path_plans << " path plans, "
      << stats.path_reuses << " answered by the kept path\n";
  Outcome out{lines, 0};
  out.json_lines = true;
  return out;
}

}  // namespace handey::cli
