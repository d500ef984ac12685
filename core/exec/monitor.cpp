#include "core/exec/monitor.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <tuple>

#include "core/collision/collision_world.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/common/json_internal.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/perception/depth_map.hpp"
#include "core/planning/back_projection.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/contacts.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Bodies around the final place that make up the assembly (back-projection's reach).
constexpr double kAssemblyReach = 0.25;
// The held part may touch the assembly when it is this close to its final place.
constexpr double kNearGoal = 0.01;
// A failed path check is repeated when the arm moved this far (max joint, rad) or this long.
constexpr double kReplanDistance = 0.05;
constexpr double kReplanPeriod = 1.0;

bool isGripperBox(const std::string& name) {
  for (const char* box : Gripper::kBoxNames) {
    if (name == box) return true;
  }
  return false;
}

int severityRank(AlarmSeverity s) {
  return s == AlarmSeverity::Critical ? 2 : (s == AlarmSeverity::Warning ? 1 : 0);
}

}  // namespace

const char* toString(AlarmKind kind) {
  switch (kind) {
    case AlarmKind::Collision:
      return "collision";
    case AlarmKind::LowClearance:
      return "low_clearance";
    case AlarmKind::NearJointLimit:
      return "near_joint_limit";
    case AlarmKind::OutsideJointLimits:
      return "outside_joint_limits";
    case AlarmKind::NearSingularity:
      return "near_singularity";
    case AlarmKind::GraspBlocksAssembly:
      return "grasp_blocks_assembly";
    case AlarmKind::NoIkAtGoal:
      return "no_ik_at_goal";
    case AlarmKind::NoPathToGoal:
      return "no_path_to_goal";
    case AlarmKind::PartOutOfView:
      return "part_out_of_view";
    case AlarmKind::RobotStateUnknown:
      return "robot_state_unknown";
  }
  return "?";
}

const char* toString(AlarmSeverity severity) {
  switch (severity) {
    case AlarmSeverity::Info:
      return "info";
    case AlarmSeverity::Warning:
      return "warning";
    case AlarmSeverity::Critical:
      return "critical";
  }
  return "?";
}

std::vector<TeleopSample> readTeleopLog(const std::string& path, int dof) {
  // A log held to the JSON documents' size limit, and no device or pipe: a line is read whole
  // before its length is checked, so neither may be endless.
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec)) {
    throw InputError(path, "", "is not a regular file");
  }
  if (const auto size = std::filesystem::file_size(path, ec); !ec && size > kMaxJsonBytes) {
    throw InputError(path, "",
                     "is " + std::to_string(size) + " bytes, more than the limit of " +
                         std::to_string(kMaxJsonBytes) + " for a teleoperation log");
  }
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "cannot open file (missing or unreadable)");
  std::vector<TeleopSample> samples;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = path + ", line " + std::to_string(number);
    if (line.size() > (std::size_t{1} << 16)) {
      throw InputError(where, "", "is longer than 65536 characters");
    }
    const Json doc = parseJsonStrict(line, where);
    const JsonCursor j(doc, where);
    j.expectKeys({"time", "q", "gripper"});
    TeleopSample s;
    s.time = j.require("time").number();
    const JsonCursor q = j.require("q");
    const std::vector<double> values = q.numbers();
    if (values.empty() || (dof > 0 && static_cast<int>(values.size()) != dof)) {
      q.fail("has " + std::to_string(values.size()) + " joint values, the arm " +
             std::to_string(dof));
    }
    s.q =
        Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
    s.opening = j.require("gripper").nonNegative();
    if (!samples.empty() && s.time < samples.back().time) {
      j.require("time").fail("runs backwards (" + fixed(s.time, 3) + " s after " +
                             fixed(samples.back().time, 3) + " s)");
    }
    samples.push_back(std::move(s));
  }
  return samples;
}

std::vector<TeleopSample> teleopFromPlan(const Plan& plan, const Eigen::VectorXd& start,
                                         double opening, double period) {
  if (!(period > 0) || !std::isfinite(period)) {
    throw InputError("", "period", "must be a positive number of seconds");
  }
  std::vector<TeleopSample> out;
  double t = 0.0;
  Eigen::VectorXd q = start;
  out.push_back({t, q, opening});
  for (const PlanOp& op : plan.ops) {
    if (op.kind == PlanOp::Kind::Open || op.kind == PlanOp::Kind::Close) {
      opening = op.opening;
      t += period;
      out.push_back({t, q, opening});
    } else if (op.kind == PlanOp::Kind::Move && !op.path.empty()) {
      const double duration = op.times.back();
      std::size_t k = 1;
      for (int i = 1;; ++i) {
        const double at = std::min(i * period, duration);
        while (k + 1 < op.times.size() && op.times[k] < at) ++k;
        if (op.path.size() == 1) {
          q = op.path.front();
        } else {
          const double span = op.times[k] - op.times[k - 1];
          const double f = span > 0 ? std::clamp((at - op.times[k - 1]) / span, 0.0, 1.0) : 1.0;
          q = op.path[k - 1] + f * (op.path[k] - op.path[k - 1]);
        }
        out.push_back({t + at, q, opening});
        if (at >= duration) break;
      }
      t += duration;
      q = op.path.back();
    }
  }
  return out;
}

static SimulatedRobotOptions robotOptions(const WorkcellPtr& model) {
  SimulatedRobotOptions options;
  options.model = model;
  return options;
}

struct Monitor::Impl {
  Scene start;
  WorkcellPtr model;
  SimulatedRobot robot;  // the model the samples move: held part, released parts
  CollisionWorld world;  // the modelled cell, parts where the model has them
  IkSolverPtr ik;
  CameraModel camera;
  bool has_camera = false;
  std::map<std::string, Pose> part_poses;  // as last given to `world`

  // The assembly around the current step's final place (back-projection), in a world of its
  // own: each body's pose in the frame of A at its goal.
  std::unique_ptr<CollisionWorld> assembly;
  std::vector<std::pair<std::string, Pose>> assembly_rel;
  std::vector<std::string> assembly_names;

  // Per grasp of the step's part (the grasp cannot change while held).
  struct GoalCheck {
    Pose in_tool = Pose::Identity();
    std::optional<Alarm> blocks;         // GraspBlocksAssembly
    std::optional<Alarm> no_ik;          // NoIkAtGoal
    std::vector<Eigen::VectorXd> above;  // free configurations above the final place
  };
  std::optional<GoalCheck> goal_check;

  // The path check's memory.
  std::vector<Eigen::VectorXd> kept_path;
  std::optional<Alarm> path_alarm;
  Eigen::VectorXd last_plan_q;
  double last_plan_time = -1e9;

  // Where the held part was taken and what it touched there.
  Pose pick_pose = Pose::Identity();
  std::vector<std::string> pick_contacts;

  // Visibility of released parts, per part: the pose checked and the alarm.
  std::map<std::string, std::pair<Pose, std::optional<Alarm>>> view;

  Impl(const Scene& scene, const WorkcellPtr& hint)
      : start(scene),
        model(Workcell::forScene(scene, hint)),
        robot(scene, robotOptions(model)),
        world(model->in(model->stateOf(scene), model->collision())),
        ik(model->ik()) {
    camera = CameraModel::fromRangeFinder(scene.range_finder);
    has_camera = true;
  }
};

Monitor::Monitor(const Scene& scene, const Task& task, const MonitorOptions& options)
    : impl_(std::make_unique<Impl>(scene, options.model)), task_(task), options_(options) {
  if (task_.steps.empty()) throw InputError(task_.source, "steps", "the task has no step");
  for (const Body& b : scene.bodies()) {
    if (b.role == BodyRole::Part) impl_->part_poses[b.name] = b.pose;
  }
  solveGoal();
}

Monitor::~Monitor() = default;

const Scene& Monitor::world() const { return impl_->robot.world(); }

void Monitor::solveGoal() {
  Impl& m = *impl_;
  m.goal_check.reset();
  m.kept_path.clear();
  m.path_alarm.reset();
  m.assembly.reset();
  m.assembly_rel.clear();
  m.assembly_names.clear();
  const Scene& now = m.robot.world();
  // The first step whose part is not at its final place yet.
  for (step_ = 0; step_ < static_cast<int>(task_.steps.size()); ++step_) {
    const SolveReport solved = solveStep(now, task_, step_, /*check_contact=*/false);
    if (solved.status == SolveReport::Status::Inconsistent) {
      throw InputError(task_.source, "steps[" + std::to_string(step_) + "].relations",
                       "the relations cannot hold together: " + solved.conflict_reason);
    }
    goal_ = solved.pose_world;
    const std::string& part = task_.steps[static_cast<std::size_t>(step_)].place;
    const Pose& at = now.body(part).pose;
    const bool placed =
        (at.translation() - goal_.translation()).norm() < 1e-3 &&
        Eigen::AngleAxisd(at.rotation().transpose() * goal_.rotation()).angle() < kPi / 180.0;
    if (!placed || now.held() == part) break;
  }
  if (step_ >= static_cast<int>(task_.steps.size())) {
    step_ = -1;
    return;
  }
  // The assembly's bodies in the frame of A at its goal, in a world of their own.
  const std::string& part = task_.steps[static_cast<std::size_t>(step_)].place;
  const std::vector<GraspObstacle> around = backProject(now, part, goal_, kAssemblyReach);
  Scene phantom = now;
  std::vector<std::string> keep;
  for (const GraspObstacle& o : around) {
    const std::string name = o.name.substr(0, o.name.rfind(" (assembled)"));
    keep.push_back(name);
    m.assembly_rel.emplace_back(name, goal_.inverse() * now.body(name).pose);
  }
  std::vector<std::string> drop;
  for (const Body& b : phantom.bodies()) {
    if (std::find(keep.begin(), keep.end(), b.name) == keep.end()) drop.push_back(b.name);
  }
  if (phantom.held()) phantom.unfix(*phantom.held());
  for (const std::string& name : drop) phantom.removeBody(name);
  m.assembly_names = keep;
  m.assembly = std::make_unique<CollisionWorld>(m.world, phantom);
}

std::vector<AlarmEvent> Monitor::update(const TeleopSample& sample) {
  Impl& m = *impl_;
  const ArmModel& arm = m.world.arm();
  if (sample.q.size() != arm.dof() || !sample.q.allFinite() || !std::isfinite(sample.time) ||
      !std::isfinite(sample.opening)) {
    throw InputError("", "sample at " + fixed(sample.time, 3) + " s",
                     "needs " + std::to_string(arm.dof()) +
                         " finite joint values, a finite "
                         "time and opening");
  }
  const std::vector<Alarm> now = evaluate(sample);
  // A change of severity (a warning that becomes critical) is a new alarm.
  const auto key = [](const Alarm& a) { return std::make_tuple(a.kind, a.subject, a.severity); };
  std::vector<AlarmEvent> events;   // raised first
  std::vector<AlarmEvent> cleared;  // then cleared
  for (const Alarm& was : active_) {
    const bool still =
        std::any_of(now.begin(), now.end(), [&](const Alarm& a) { return key(a) == key(was); });
    if (!still) cleared.push_back({AlarmEvent::Type::Cleared, sample.time, was});
  }
  std::vector<Alarm> next;
  for (Alarm a : now) {
    const auto was = std::find_if(active_.begin(), active_.end(),
                                  [&](const Alarm& b) { return key(a) == key(b); });
    if (was == active_.end()) {
      a.raised_at = sample.time;
      events.push_back({AlarmEvent::Type::Raised, sample.time, a});
    } else {
      a.raised_at = was->raised_at;
    }
    next.push_back(std::move(a));
  }
  events.insert(events.end(), cleared.begin(), cleared.end());
  std::stable_sort(next.begin(), next.end(), [](const Alarm& a, const Alarm& b) {
    return severityRank(a.severity) > severityRank(b.severity);
  });
  active_ = std::move(next);
  return events;
}

// One sample's evaluation: the sample, what the model says after it, the alarms raised.
struct Monitor::Sample {
  explicit Sample(const TeleopSample& sample) : in(sample) {}
  const TeleopSample& in;
  std::vector<Alarm> alarms;
  std::optional<HeldPart> held;
  double opening = 0.0;
  std::string part;  // the current step's part ("" once every step is done)
  bool holding_part = false;
  bool near_goal = false;  // holding it, close to its final place
  bool near_pick = false;  // holding a part, close to where it was taken
  void raise(AlarmKind kind, AlarmSeverity severity, std::string subject, std::string message) {
    alarms.push_back({kind, severity, std::move(subject), std::move(message), in.time});
  }
};

// Moves the model to the sample (held part, released parts, a grasp or a release re-solves
// the goal) and fills in what the checks ask of it; false when the sample is refused.
bool Monitor::moveModel(Sample& s) {
  Impl& m = *impl_;
  const ArmModel& arm = m.world.arm();
  const Gripper& gripper = m.world.gripper();
  if (!arm.withinLimits(s.in.q, 1e-9)) {
    for (int j = 0; j < arm.dof(); ++j) {
      const double lo = arm.lowerLimits()(j), hi = arm.upperLimits()(j);
      if (s.in.q(j) < lo - 1e-9 || s.in.q(j) > hi + 1e-9) {
        s.raise(AlarmKind::OutsideJointLimits, AlarmSeverity::Critical,
                "joint " + std::to_string(j + 1),
                "joint " + std::to_string(j + 1) + " at " + fixed(s.in.q(j) * 180 / kPi, 1) +
                    " deg is outside its limits [" + fixed(lo * 180 / kPi, 1) + ", " +
                    fixed(hi * 180 / kPi, 1) + "] deg: the sample is not taken");
      }
    }
    return false;
  }
  const std::optional<std::string> held_before = m.robot.world().held();
  try {
    m.robot.moveJoints({m.robot.currentJoints(), s.in.q}, {0.0, 0.0});
    m.robot.setGripper(gripper.clampOpening(s.in.opening));
  } catch (const DriverError& e) {
    throw InputError("", "sample at " + fixed(s.in.time, 3) + " s", e.what());
  }
  const Scene& model = m.robot.world();
  for (const Body& b : model.bodies()) {
    if (b.role != BodyRole::Part || model.held() == b.name) continue;
    Pose& was = m.part_poses[b.name];
    if (!was.isApprox(b.pose, 1e-12)) {
      was = b.pose;
      m.world.setBodyPose(b.name, b.pose);
    }
  }
  if (model.held() != held_before) {
    // A grasp or a release: the step may be done, and every per-grasp answer is stale.
    if (model.held()) {
      m.pick_pose = model.body(*model.held()).pose;
      m.pick_contacts = touchingBodies(model, *model.held(), model.body(*model.held()).pose);
    }
    solveGoal();
  }
  const std::optional<std::string>& held_name = model.held();
  if (held_name) s.held = HeldPart{*held_name, model.heldInTool()};
  s.opening = m.robot.currentOpening();
  s.part = step_ >= 0 ? task_.steps[static_cast<std::size_t>(step_)].place : "";
  s.holding_part = step_ >= 0 && held_name == s.part;
  s.near_goal =
      s.holding_part &&
      ((arm.toolPose(s.in.q) * model.heldInTool()).translation() - goal_.translation()).norm() <
          kNearGoal;

  s.near_pick =
      held_name &&
      (model.body(*held_name).pose.translation() - m.pick_pose.translation()).norm() < kNearGoal;

  return true;
}

// Contact with the modelled world, and clearance below the threshold.
void Monitor::checkContacts(Sample& s) const {
  Impl& m = *impl_;
  const Scene& model = m.robot.world();
  const std::optional<HeldPart>& held = s.held;
  const double opening = s.opening;
  const std::string& part = s.part;
  {
    CollisionQuery query;
    query.all_pairs = true;
    const CollisionReport r = m.world.check(s.in.q, opening, held, query);
    for (const auto& [a, b] : r.pairs) {
      // The held part meeting its assembly at the final place is the goal, not a collision.
      if (s.near_goal && a == part &&
          std::find(m.assembly_names.begin(), m.assembly_names.end(), b) !=
              m.assembly_names.end()) {
        continue;
      }
      // ... nor is it, just taken, still touching what it rested on.
      if (held && a == held->name && s.near_pick &&
          std::find(m.pick_contacts.begin(), m.pick_contacts.end(), b) != m.pick_contacts.end()) {
        continue;
      }
      s.raise(AlarmKind::Collision, AlarmSeverity::Critical, a + " / " + b,
              a + " is in contact with " + b);
    }
    CollisionQuery near;
    near.self = false;
    near.want_clearance = true;
    near.clearance_limit = options_.clearance_threshold;
    // The operator is meant to come close to the part to take and, holding it, to where it
    // goes; those do not count for clearance (contact with them still does, above).
    if (step_ >= 0 && !s.holding_part) near.ignore_bodies.push_back(part);
    if (s.holding_part) near.ignore_bodies = m.assembly_names;
    if (step_ >= 0 && !s.holding_part) {
      // ... and the bodies the part rests on while the fingers reach around it.
      for (std::string& name : touchingBodies(model, part, model.body(part).pose))
        near.ignore_bodies.push_back(std::move(name));
    }
    const CollisionReport c = m.world.check(s.in.q, opening, held, near);
    if (r.pairs.empty() && c.clearance < options_.clearance_threshold &&
        !c.closest_pair.first.empty()) {
      s.raise(AlarmKind::LowClearance, AlarmSeverity::Warning,
              c.closest_pair.first + " / " + c.closest_pair.second,
              "clearance " + fixed(c.clearance * 1000.0, 1) + " mm between " +
                  c.closest_pair.first + " and " + c.closest_pair.second + ", below " +
                  fixed(options_.clearance_threshold * 1000.0, 0) + " mm");
    }
  }
}

// Joints near their limits, the arm near a singularity.
void Monitor::checkJoints(Sample& s) const {
  Impl& m = *impl_;
  const ArmModel& arm = m.world.arm();
  for (int j = 0; j < arm.dof(); ++j) {
    const double to_lower = s.in.q(j) - arm.lowerLimits()(j);
    const double to_upper = arm.upperLimits()(j) - s.in.q(j);
    const double margin = std::min(to_lower, to_upper);
    if (margin < options_.joint_limit_margin) {
      s.raise(AlarmKind::NearJointLimit, AlarmSeverity::Warning, "joint " + std::to_string(j + 1),
              "joint " + std::to_string(j + 1) + " is " + fixed(margin * 180 / kPi, 1) +
                  " deg from its " + (to_lower < to_upper ? "lower" : "upper") + " limit");
    }
  }
  {
    const Eigen::MatrixXd jac = arm.jacobian(s.in.q);
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(jac, Eigen::ComputeFullV);
    const Eigen::Index last = svd.singularValues().size() - 1;
    const double smallest = svd.singularValues()(last);
    if (smallest < options_.singularity_threshold) {
      // The joint motion the tool barely feels says which singularity it is (joints 4 and 6
      // together: the wrist; 2, 3 and 5: the elbow stretched).
      std::string joints;
      const Eigen::VectorXd v = svd.matrixV().col(last);
      for (Eigen::Index j = 0; j < v.size(); ++j) {
        if (std::abs(v(j)) > 0.3) joints += (joints.empty() ? "" : ", ") + std::to_string(j + 1);
      }
      s.raise(AlarmKind::NearSingularity, AlarmSeverity::Warning, "arm",
              "near a singularity (smallest singular value of the Jacobian " + fixed(smallest, 4) +
                  ", below " + fixed(options_.singularity_threshold, 3) + "): turning joint(s) " +
                  joints + " together barely moves the tool, so some tool motions need large " +
                  "joint speeds");
    }
  }
}

// Holding the step's part: whether the grasp in hand permits the assembly, whether the arm
// reaches the final place with it, and a path from here to above it.
void Monitor::checkGoal(Sample& s) {
  Impl& m = *impl_;
  const ArmModel& arm = m.world.arm();
  const Scene& model = m.robot.world();
  const std::optional<HeldPart>& held = s.held;
  const double opening = s.opening;
  const std::string& part = s.part;
  if (!m.goal_check || !m.goal_check->in_tool.isApprox(model.heldInTool(), 1e-9)) {
    ++stats_.goal_checks;
    Impl::GoalCheck g;
    g.in_tool = model.heldInTool();
    // Back-projection: the assembly carried into the held part's current frame. The
    // gripper inside it now is the gripper inside it at the final place.
    const Pose part_now = arm.toolPose(s.in.q) * g.in_tool;
    for (const auto& [name, rel] : m.assembly_rel) m.assembly->setBodyPose(name, part_now * rel);
    CollisionQuery query;
    query.all_pairs = true;
    query.self = false;
    const CollisionReport r = m.assembly->check(s.in.q, opening, std::nullopt, query);
    for (const auto& [a, b] : r.pairs) {
      if (!isGripperBox(a) && !isGripperBox(b)) continue;
      g.blocks =
          Alarm{AlarmKind::GraspBlocksAssembly, AlarmSeverity::Critical, part,
                "the grasp in hand does not permit the assembly: at " + part +
                    "'s final place the " + (isGripperBox(a) ? a : b) + " would be inside " +
                    (isGripperBox(a) ? b : a) + "; put " + part + " down and take it another way",
                0.0};
      break;
    }
    const Pose tool_goal = goal_ * g.in_tool.inverse();
    const IkSolutions at = m.ik->solve(tool_goal);
    std::string blocked;
    if (!g.blocks) {
      Pose above = tool_goal;
      above.translation().z() += options_.pre_distance;
      const IkSolutions up = m.ik->solve(above);
      for (const IkJoints& branch : at.solutions) {
        const Eigen::VectorXd q_goal(branch);
        CollisionQuery all;
        all.all_pairs = true;
        bool free = true;
        for (const auto& [a, b] : m.world.check(q_goal, opening, held, all).pairs) {
          if (a == part) continue;  // the part meeting its assembly
          free = false;
          blocked = a + " / " + b;
          break;
        }
        if (!free) continue;
        // The branch above it nearest in joints, free.
        std::optional<Eigen::VectorXd> best;
        for (const IkJoints& u : up.solutions) {
          const Eigen::VectorXd qu(u);
          if ((qu - q_goal).cwiseAbs().maxCoeff() > 0.5) continue;
          if (!best || (qu - q_goal).norm() < (*best - q_goal).norm()) best = qu;
        }
        if (best && !m.world.check(*best, opening, held).collision) g.above.push_back(*best);
      }
      if (!at.ok()) {
        g.no_ik = Alarm{AlarmKind::NoIkAtGoal, AlarmSeverity::Critical, part,
                        "no arm configuration puts " + part +
                            " at its final place with the grasp in hand (" + at.reason +
                            "); put it down and take it another way",
                        0.0};
      } else if (g.above.empty()) {
        g.no_ik = Alarm{AlarmKind::NoIkAtGoal, AlarmSeverity::Critical, part,
                        "every arm configuration that puts " + part +
                            " at its final place with this grasp collides" +
                            (blocked.empty() ? std::string(" or cannot be reached from above")
                                             : " (" + blocked + ")"),
                        0.0};
      }
    }
    m.goal_check = std::move(g);
    m.kept_path.clear();
    m.path_alarm.reset();
    m.last_plan_time = -1e9;
  }
  const Impl::GoalCheck& g = *m.goal_check;
  if (g.blocks) s.alarms.push_back(*g.blocks);
  if (g.no_ik) s.alarms.push_back(*g.no_ik);
  // --- is there a path from here to above the final place? ---
  if (!g.blocks && !g.no_ik && !s.near_goal) {
    MotionRequest request;
    request.start = s.in.q;
    request.opening = opening;
    request.held = held;
    bool found = false;
    // The kept path: joined from here by one free straight segment, it still answers.
    if (!options_.keep_path) m.kept_path.clear();
    if (!m.kept_path.empty()) {
      const std::size_t n = m.kept_path.size();
      for (const std::size_t k : {n - 1, n / 2, std::size_t{0}}) {
        const SegmentReport joined = m.world.checkSegment(s.in.q, m.kept_path[k], opening, held);
        if (!joined.collision) {
          found = true;
          m.kept_path.erase(m.kept_path.begin(),
                            m.kept_path.begin() + static_cast<std::ptrdiff_t>(k));
          m.kept_path.insert(m.kept_path.begin(), s.in.q);
          ++stats_.path_reuses;
          break;
        }
      }
    }
    const bool retry = m.last_plan_q.size() != s.in.q.size() ||
                       (s.in.q - m.last_plan_q).cwiseAbs().maxCoeff() > kReplanDistance ||
                       s.in.time - m.last_plan_time > kReplanPeriod;
    if (!found && (!m.path_alarm || retry || !options_.keep_path)) {
      std::string why;
      bool stopped = false;
      for (const Eigen::VectorXd& goal : g.above) {
        ++stats_.path_plans;
        request.goal = goal;
        request.time_limit_s = options_.path_time_limit_s;
        request.seed = options_.seed;
        request.stop = options_.stop;
        const PlannedMotion planned = planMotion(m.world, request);
        const StageStatus ended = planned.result.stage.status;
        if (ended == StageStatus::Timeout || ended == StageStatus::Cancelled) {
          ++stats_.path_stopped;
          stopped = true;  // no verdict: a search cut short proves nothing either way
          break;
        }
        if (planned.result.status == MotionStatus::Solved) {
          m.kept_path = planned.result.path;
          found = true;
          break;
        }
        if (planned.result.status == MotionStatus::StartInCollision) {
          found = true;  // the collision alarm says it; no path verdict from inside a body
          break;
        }
        why = planned.result.stage.reason;
      }
      if (!stopped) {
        m.last_plan_q = s.in.q;
        m.last_plan_time = s.in.time;
        m.path_alarm.reset();
      }
      if (!found && !stopped) {
        m.path_alarm =
            Alarm{AlarmKind::NoPathToGoal, AlarmSeverity::Warning, part,
                  "no collision-free path found from here to above " + part +
                      "'s final place within " + fixed(options_.path_time_limit_s * 1000, 0) +
                      " ms" + (why.empty() ? "" : " (" + why + ")"),
                  0.0};
      }
    } else if (found) {
      m.path_alarm.reset();
    }
    if (m.path_alarm) s.alarms.push_back(*m.path_alarm);
  }
}

// Early warning: the fingers around the part, not closed yet, where a grasp would block the
// assembly.
void Monitor::warnGraspAround(Sample& s) {
  Impl& m = *impl_;
  const ArmModel& arm = m.world.arm();
  const Scene& model = m.robot.world();
  const double opening = s.opening;
  const std::string& part = s.part;
  const Gripper& gripper = m.world.gripper();
  const Body& body = model.body(part);
  const Pose tool = arm.toolPose(s.in.q);
  const Pose in_tool = tool.inverse() * body.pose;
  const Pose gripper_frame = tool * model.gripper.mount_pose;
  const Eigen::Vector3d centre = body.pose * body.geometry->bounds().center();
  const Eigen::Vector3d in_gripper = gripper_frame.inverse() * centre;
  const bool around =
      in_gripper.head<2>().norm() < 0.5 * gripper.openingMax() && std::abs(in_gripper.z()) < 0.2;
  if (around) {
    for (const auto& [name, rel] : m.assembly_rel)
      m.assembly->setBodyPose(name, tool * in_tool * rel);
    CollisionQuery query;
    query.all_pairs = true;
    query.self = false;
    for (const auto& [a, b] : m.assembly->check(s.in.q, opening, std::nullopt, query).pairs) {
      if (!isGripperBox(a) && !isGripperBox(b)) continue;
      s.raise(AlarmKind::GraspBlocksAssembly, AlarmSeverity::Warning, part,
              "grasping " + part + " here would not permit the assembly: at its final place the " +
                  (isGripperBox(a) ? a : b) + " would be inside " + (isGripperBox(a) ? b : a));
      break;
    }
  }
}

// Parts left where the range finder cannot see them.
void Monitor::checkVisibility(Sample& s) {
  Impl& m = *impl_;
  const Scene& model = m.robot.world();
  if (m.has_camera) {
    for (const Body& b : model.bodies()) {
      if (b.role != BodyRole::Part || model.held() == b.name || !b.geometry) continue;
      const Pose& at_start = m.start.body(b.name).pose;
      if ((b.pose.translation() - at_start.translation()).norm() < options_.moved_distance) {
        m.view.erase(b.name);
        continue;
      }
      auto it = m.view.find(b.name);
      if (it == m.view.end() || !it->second.first.isApprox(b.pose, 1e-12)) {
        // The share of the part's corners the range finder's image holds, in range.
        int seen = 0;
        const auto& vertices = b.geometry->vertices();
        const Pose world_to_camera = m.camera.pose.inverse();
        for (const Eigen::Vector3d& v : vertices) {
          const Eigen::Vector3d p = world_to_camera * (b.pose * v);
          if (p.z() < m.camera.min_range || p.z() > m.camera.max_range) continue;
          const Eigen::Vector2d uv = m.camera.project(p);
          if (uv.x() >= 0 && uv.y() >= 0 && uv.x() < m.camera.width && uv.y() < m.camera.height)
            ++seen;
        }
        std::optional<Alarm> alarm;
        if (2 * seen < static_cast<int>(vertices.size())) {
          alarm = Alarm{AlarmKind::PartOutOfView, AlarmSeverity::Warning, b.name,
                        b.name + " was left where the range finder cannot see it (" +
                            std::to_string(seen) + " of " + std::to_string(vertices.size()) +
                            " corners in view): it could not be located again",
                        0.0};
        }
        it = m.view.insert_or_assign(b.name, std::make_pair(b.pose, alarm)).first;
      }
      if (it->second.second) {
        Alarm a = *it->second.second;
        a.raised_at = s.in.time;
        s.alarms.push_back(a);
      }
    }
  }
}

std::vector<Alarm> Monitor::evaluate(const TeleopSample& sample) {
  ++stats_.evaluations;
  const auto t_start = std::chrono::steady_clock::now();
  auto t = t_start;
  // Each check's time goes to its phase; the whole to the total.
  const auto lap = [&](const char* phase) {
    const auto now = std::chrono::steady_clock::now();
    stats_.timing.add(phase, std::chrono::duration<double, std::milli>(now - t).count());
    t = now;
  };
  Sample s(sample);
  const bool moved = moveModel(s);
  lap("model");
  if (moved) {
    checkContacts(s);
    lap("contacts");
    checkJoints(s);
    lap("joints");
    if (s.holding_part) {
      checkGoal(s);
    } else if (step_ >= 0 && !s.held) {
      warnGraspAround(s);
    }
    lap("goal");
    checkVisibility(s);
    lap("visibility");
  }
  stats_.timing.total_ms += msSince(t_start);
  return s.alarms;
}

}  // namespace handey
