// handey-cli monitor: replays a teleoperation log through the monitor the workstation's
// monitoring mode uses, or watches a connected controller's reported states, and prints the
// alarm timeline as JSON lines.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/exec/monitor.hpp"
#include "core/exec/network_robot.hpp"
#include "core/perception/depth_io.hpp"
#include "core/perception/occupancy.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

namespace {

Json eventJson(const AlarmEvent& e) {
  const auto rounded = [](double t) { return std::round(t * 1e6) / 1e6; };
  return Json{{"time", rounded(e.time)},
              {"event", e.type == AlarmEvent::Type::Raised ? "raised" : "cleared"},
              {"alarm", toString(e.alarm.kind)},
              {"severity", toString(e.alarm.severity)},
              {"subject", e.alarm.subject},
              {"message", e.alarm.message},
              {"raised_at", rounded(e.alarm.raised_at)}};
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::min<double>(v.size() - 1, std::floor(p * v.size())))];
}

// monitor --robot: the controller's reported states, asked for at --rate, each evaluated as
// it arrives; the time from a state's arrival to its alarms is the latency. A controller that
// stops answering within the deadman's 0.1 s raises robot_state_unknown.
Outcome monitorRobot(const Args& args, std::ostream& err, Monitor& monitor) {
  const double duration = args.number("duration", 5.0);
  const double rate = args.number("rate", 50.0);
  if (!(duration > 0 && duration <= 3600)) {
    throw InputError("", "--duration", "must be seconds in (0, 3600]");
  }
  if (!(rate >= 1 && rate <= 500)) throw InputError("", "--rate", "must be 1 to 500 per second");
  NetworkRobotOptions link = linkOptions(args);
  link.observer = true;
  link.reply_timeout = std::chrono::milliseconds(100);
  std::unique_ptr<NetworkRobot> robot;
  try {
    robot = std::make_unique<NetworkRobot>(link);
  } catch (const DriverError& e) {
    Outcome refused{Json::array({Json{{"event", "refused"}, {"reason", e.what()}}}), 1};
    refused.json_lines = true;
    return refused;
  }
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  Json lines = Json::array();
  std::vector<double> latency_ms;
  int samples = 0, raised = 0;
  for (long long k = 1; std::chrono::duration<double>(Clock::now() - t0).count() < duration; ++k) {
    try {
      robot->refreshState();
    } catch (const DriverError& e) {
      AlarmEvent lost;
      lost.time = std::chrono::duration<double>(Clock::now() - t0).count();
      lost.alarm.kind = AlarmKind::RobotStateUnknown;
      lost.alarm.severity = AlarmSeverity::Critical;
      lost.alarm.subject = "robot link";
      lost.alarm.message = e.what();
      lost.alarm.raised_at = lost.time;
      lines.push_back(eventJson(lost));
      ++raised;
      break;
    }
    const auto got = Clock::now();
    TeleopSample sample;
    sample.time = std::chrono::duration<double>(got - t0).count();
    sample.q = robot->currentJoints();
    sample.opening = robot->currentOpening();
    const std::vector<AlarmEvent> events = monitor.update(sample);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - got).count();
    latency_ms.push_back(ms);
    ++samples;
    for (const AlarmEvent& e : events) {
      raised += e.type == AlarmEvent::Type::Raised;
      Json j = eventJson(e);
      j["latency_ms"] = ms;
      lines.push_back(std::move(j));
    }
    std::this_thread::sleep_until(t0 + k * period);
  }
  const double median = percentile(latency_ms, 0.5), p95 = percentile(latency_ms, 0.95);
  lines.push_back(Json{
      {"event", "summary"},
      {"samples", samples},
      {"rate", samples / std::max(1e-9, std::chrono::duration<double>(Clock::now() - t0).count())},
      {"latency_ms_median", median},
      {"latency_ms_p95", p95},
      {"driver", robot->name()}});
  err << "handey-cli monitor: " << samples << " states of " << robot->name() << ", " << raised
      << " alarm(s) raised; state to alarm " << median << " ms median, " << p95 << " ms p95\n";
  Outcome out{lines, 0};
  out.json_lines = true;
  return out;
}

}  // namespace

Outcome runMonitor(const Args& args, std::ostream& err) {
  Scene scene = loadScene(args.require("scene"));
  const Task task = loadTask(args.require("task"));
  const bool watch = args.has("robot");
  if (watch && args.has("teleop")) {
    throw InputError("", "--teleop", "give either --teleop or --robot");
  }
  MonitorOptions options;
  options.clearance_threshold = args.number("clearance", options.clearance_threshold);
  if (!(options.clearance_threshold > 0)) {
    throw InputError("", "--clearance", "must be a positive distance in metres");
  }
  options.seed = static_cast<std::uint64_t>(args.number("seed", 1));
  std::string log_path;
  std::vector<TeleopSample> samples;
  if (!watch) {
    log_path = args.require("teleop");
    const int dof = loadSceneArm(scene, /*load_meshes=*/false)->dof();
    samples = readTeleopLog(log_path, dof);
  }
  // What the range finder sees of the clutter counts for the clearance and collision alarms.
  std::vector<std::string> parts;
  for (const TaskStep& s : task.steps) parts.push_back(s.place);
  if (args.has("depth") || args.has("camera")) {
    const DepthMap map = readDepthArgs(args, scene);
    scene.sensed = senseOccupancy(scene, options.seed, parts, &map);
  } else {
    scene.sensed = senseOccupancy(scene, options.seed, parts);
  }
  if (watch) {
    Monitor monitor(scene, task, options);
    return monitorRobot(args, err, monitor);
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
      lines.push_back(eventJson(e));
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
