#include "core/task/partial.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/collision/collision_world.hpp"
#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/planning/back_projection.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/planning/placements.hpp"
#include "core/planning/time_parameterization.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/plan_building_internal.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/contacts.hpp"

namespace handey {
namespace {

using Clock = std::chrono::steady_clock;
using Path = std::vector<Eigen::VectorXd>;
constexpr double kPi = 3.14159265358979323846;
// Alignment: turns about the axis tried after the nearest one, either way.
constexpr double kTurnStep = 15.0 * kPi / 180.0;
constexpr int kTurns = 12;

// A partial request's workspace (the operator's world, a state of the workcell model) and
// where the arm starts.
struct Cell : plan_building::Workspace {
  Eigen::VectorXd q;
  double opening;
  std::optional<HeldPart> held;
  const PartialOptions& options;
  std::uint64_t next_seed;

  Cell(const Scene& scene, const PartialOptions& opts)
      : Workspace(Workcell::forScene(scene, opts.model), scene),
        q(sceneConfiguration(scene, model->arm())),
        opening(gripper.clampOpening(scene.state.gripper_opening)),
        options(opts),
        next_seed(opts.seed * 6151 + 3) {
    if (scene.held()) held = HeldPart{*scene.held(), scene.heldInTool()};
  }
};

Plan newPlan(const Scene& scene, const PartialOptions& options) {
  requireKnownRobotState(scene);
  Plan plan;
  plan.status = Plan::Status::Ok;
  plan.seed = options.seed;
  plan.scene = scene.source;
  plan.scene_fingerprint = sceneFingerprint(scene);
  // What the scene says the range finder saw (the command line senses it): every motion of the
  // portion avoids it, and validation checks it again.
  if (!scene.sensed.source.empty() || !scene.sensed.empty()) plan.sensed = scene.sensed;
  return plan;
}

Plan failed(Plan plan, const std::string& stage, const std::string& reason) {
  plan.status = Plan::Status::Failed;
  plan.failed_stage = stage;
  plan.failure_reason = reason;
  plan.ops.clear();
  return plan;
}

// A failure the caller's stop caused is reported as such (the search was cut short), not as
// a portion without solution.
void finish(Plan& plan, Clock::time_point t0, const PartialOptions& options) {
  if (plan.status == Plan::Status::Failed && options.stop.stopNow() &&
      plan.failed_stage != "cancelled" && plan.failed_stage != "timeout") {
    const bool by_token = options.stop.status() == StageStatus::Cancelled;
    plan.failure_reason = std::string(by_token ? "cancelled" : "the deadline passed") + " during " +
                          plan.failed_stage + " (" + plan.failure_reason + ")";
    plan.failed_stage = by_token ? "cancelled" : "timeout";
  }
  if (plan.status == Plan::Status::Ok) {
    for (const PlanOp& op : plan.ops) {
      if (op.kind != PlanOp::Kind::Move) continue;
      plan.metrics.duration_s += op.times.back();
      for (std::size_t i = 0; i + 1 < op.path.size(); ++i)
        plan.metrics.joint_travel += (op.path[i + 1] - op.path[i]).norm();
    }
  }
  plan.timing_ms.emplace_back("total", msSince(t0));
}

// IK branches of a tool pose, nearest `near` first (max joint difference).
std::vector<Eigen::VectorXd> branches(const Cell& c, const Pose& tool, const Eigen::VectorXd& near,
                                      std::string* why = nullptr) {
  IkSolutions s;
  c.ik->solve(tool, near, s);
  if (!s.ok() && why != nullptr) *why = s.reason;
  std::vector<Eigen::VectorXd> out;
  for (const IkJoints& b : s.solutions) out.emplace_back(b);
  std::sort(out.begin(), out.end(), [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return (a - near).cwiseAbs().maxCoeff() < (b - near).cwiseAbs().maxCoeff();
  });
  return out;
}

std::optional<Path> linePath(const Cell& c, const Eigen::VectorXd& q0, const Pose& target) {
  return plan_building::toolLine(c.arm(), *c.ik, q0, target);
}

PlanOp moveOp(const Cell& c, int step, const std::string& purpose, Path path,
              const std::string& planner, double opening, const std::optional<HeldPart>& held,
              std::vector<std::string> contacts = {}) {
  return plan_building::timedMove(step, purpose, std::move(path), planner, opening, held,
                                  std::move(contacts), c.vmax, c.amax);
}

PlanOp gripperOp(PlanOp::Kind kind, int step, double opening) {
  PlanOp op;
  op.kind = kind;
  op.task_step = step;
  op.opening = opening;
  return op;
}

// A straight move whose last waypoint has the held part touching `contacts`.
std::optional<Path> contactEnd(const Cell& c, const Path& path, double opening,
                               const std::optional<HeldPart>& held,
                               const std::vector<std::string>& contacts, std::string* why) {
  return plan_building::contactMove(c.collision, c.world, path, opening, held, contacts, true, why);
}

std::optional<Path> gross(Cell& c, const Eigen::VectorXd& from, const Eigen::VectorXd& to,
                          double opening, const std::optional<HeldPart>& held, std::string* planner,
                          std::string* why) {
  MotionRequest request{};
  request.start = from;
  request.goal = to;
  request.opening = opening;
  request.held = held;
  request.time_limit_s = c.options.motion_time_limit_s;
  request.seed = c.next_seed++;
  request.stop = c.options.stop;
  const PlannedMotion m = planMotion(c.collision, request);
  if (m.result.status != MotionStatus::Solved) {
    *why = std::string(toString(m.result.status)) +
           (m.result.stage.reason.empty() ? "" : ": " + m.result.stage.reason) +
           (m.result.colliding_pair.first.empty() ? ""
                                                  : " (" + m.result.colliding_pair.first + " / " +
                                                        m.result.colliding_pair.second + ")");
    return std::nullopt;
  }
  *planner = m.result.planner;
  return m.result.path;
}

// With the held part resting on something (just taken off the table), straight up first.
std::optional<std::string> departIfTouching(Cell& c, int step, std::vector<PlanOp>& ops) {
  if (!c.held) return std::nullopt;
  const Pose part_now = c.arm().toolPose(c.q) * c.held->in_tool;
  const std::vector<std::string> support = touchingBodies(c.world, c.held->name, part_now);
  if (support.empty()) return std::nullopt;
  Pose up = c.arm().toolPose(c.q);
  up.translation().z() += c.options.lift;
  std::optional<Path> path = linePath(c, c.q, up);
  if (!path) return "no continuous IK lifting " + c.held->name + " off " + support.front();
  // The contact is at the start: check the reversed path with the contact at its end.
  Path reversed(path->rbegin(), path->rend());
  std::string why;
  const std::optional<Path> checked = contactEnd(c, reversed, c.opening, c.held, support, &why);
  if (!checked) return "lifting " + c.held->name + ": " + why;
  Path lift(checked->rbegin(), checked->rend());
  ops.push_back(moveOp(c, step, "lift", lift, "line", c.opening, c.held, support));
  ops.back().contact_end = PlanOp::ContactEnd::First;
  c.q = lift.back();
  return std::nullopt;
}

// Puts the held part at `target` (world): gross motion above, straight down; with `release`,
// open, unfix and back up. Appends the ops; updates c.q, c.opening, c.held.
std::optional<std::string> placeHeld(Cell& c, int step, const Pose& target, bool release,
                                     const std::string& where, const std::string& down_purpose,
                                     std::vector<PlanOp>& ops) {
  const HeldPart held = *c.held;
  const Pose tool_at = target * held.in_tool.inverse();
  std::string ik_why;
  const std::vector<Eigen::VectorXd> at = branches(c, tool_at, c.q, &ik_why);
  if (at.empty()) return "no IK " + where + ": " + ik_why;
  const std::vector<std::string> contacts = touchingBodies(c.world, held.name, target);
  const double descent =
      plan_building::descentHeight(c.world, held.name, target, contacts, c.options.pre_distance);
  CollisionQuery all;
  all.all_pairs = true;
  std::string last = "every IK branch collides " + where;
  for (const Eigen::VectorXd& q_at : at) {
    bool free = true;
    for (const auto& [a, b] : c.collision.check(q_at, c.opening, held, all).pairs) {
      if (a == held.name && std::find(contacts.begin(), contacts.end(), b) != contacts.end())
        continue;
      free = false;
      last = "every IK branch collides " + where + " (" + a + " / " + b + ")";
      break;
    }
    if (!free) continue;
    Pose above = tool_at;
    above.translation().z() += descent;
    const std::optional<Path> up_path = linePath(c, q_at, above);
    if (!up_path) {
      last = "no continuous IK above the place " + where;
      continue;
    }
    const Eigen::VectorXd q_above = up_path->back();
    const Path down_path(up_path->rbegin(), up_path->rend());
    std::string why;
    const std::optional<Path> down = contactEnd(c, down_path, c.opening, held, contacts, &why);
    if (!down) {
      last = "going down " + where + ": " + why;
      continue;
    }
    std::string planner;
    const std::optional<Path> to_above = gross(c, c.q, q_above, c.opening, held, &planner, &why);
    if (!to_above) {
      last = "no path above the place " + where + ": " + why;
      continue;
    }
    std::vector<PlanOp> out;
    out.push_back(moveOp(c, step, "above " + where, *to_above, planner, c.opening, held));
    out.push_back(moveOp(c, step, down_purpose, *down, "line", c.opening, held, contacts));
    out.back().contact_end = PlanOp::ContactEnd::Last;
    double opening = c.opening;
    Eigen::VectorXd q_end = down->back();
    if (release) {
      const double open = std::min(c.gripper.openingMax(), c.opening + 0.01);
      const Pose left = c.arm().toolPose(down->back()) * held.in_tool;
      c.collision.setBodyPose(held.name, left);
      if (auto problem = plan_building::firstCollision(c.collision, *up_path, open, std::nullopt)) {
        c.collision.setBodyPose(held.name, c.world.body(held.name).pose);
        last = "retreat " + where + ": " + *problem;
        continue;
      }
      out.push_back(gripperOp(PlanOp::Kind::Open, step, open));
      PlanOp unfix;
      unfix.kind = PlanOp::Kind::Unfix;
      unfix.task_step = step;
      unfix.part = held.name;
      unfix.pose = left;
      out.push_back(unfix);
      out.push_back(moveOp(c, step, "retreat", *up_path, "line", open, std::nullopt));
      opening = open;
      q_end = up_path->back();
      c.held.reset();
    }
    ops.insert(ops.end(), out.begin(), out.end());
    c.q = q_end;
    c.opening = opening;
    return std::nullopt;
  }
  return last;
}

const Body& requireBody(const Scene& scene, const std::string& name, const std::string& field,
                        bool part_only) {
  const Body* body = scene.findBody(name);
  if (body == nullptr) {
    throw InputError(scene.source, field, "unknown body '" + name + "'");
  }
  if (part_only && body->role != BodyRole::Part) {
    throw InputError(scene.source, field,
                     "'" + name + "' is " + toString(body->role) + ", not a part");
  }
  if (!part_only && body->role == BodyRole::Clutter) {
    throw InputError(scene.source, field,
                     "'" + name + "' is clutter, which the planner does not model");
  }
  return *body;
}

Axis unitAxis(const Axis& axis, const std::string& field) {
  if (!axis.point.allFinite() || !axis.direction.allFinite() || axis.direction.norm() < 1e-9) {
    throw InputError("", field, "needs a finite point and a finite non-zero direction");
  }
  return Axis{axis.point, axis.direction.normalized()};
}

int stepPlacing(const Task& task, const std::string& part) {
  for (std::size_t k = 0; k < task.steps.size(); ++k) {
    if (task.steps[k].place == part) return static_cast<int>(k);
  }
  return -1;
}

}  // namespace

Axis faceAxis(const Scene& scene, const std::string& part, int face) {
  const Body& body = requireBody(scene, part, "part", false);
  const auto& faces = body.geometry->faces();
  if (face < 0 || face >= static_cast<int>(faces.size())) {
    throw InputError(scene.source, "face",
                     "face " + std::to_string(face) + " is out of range: '" + part + "' has " +
                         std::to_string(faces.size()) + " faces (0 to " +
                         std::to_string(static_cast<int>(faces.size()) - 1) + ")");
  }
  const Face& f = faces[static_cast<std::size_t>(face)];
  return Axis{f.centroid, f.normal};
}

Axis edgeAxis(const Scene& scene, const std::string& part, int edge) {
  const Body& body = requireBody(scene, part, "part", false);
  const auto& edges = body.geometry->edges();
  if (edge < 0 || edge >= static_cast<int>(edges.size())) {
    throw InputError(scene.source, "edge",
                     "edge " + std::to_string(edge) + " is out of range: '" + part + "' has " +
                         std::to_string(edges.size()) + " edges");
  }
  const Edge& e = edges[static_cast<std::size_t>(edge)];
  return Axis{e.p0, (e.p1 - e.p0).normalized()};
}

Pose alignedToolPose(const Pose& tool_now, const Axis& tool_axis, const Axis& target_world,
                     double turn) {
  const Eigen::Vector3d d_now = (tool_now.linear() * tool_axis.direction).normalized();
  const Eigen::Vector3d d_goal = target_world.direction.normalized();
  const Eigen::Quaterniond nearest = Eigen::Quaterniond::FromTwoVectors(d_now, d_goal);
  Pose tool = Pose::Identity();
  tool.linear() = Eigen::AngleAxisd(turn, d_goal).toRotationMatrix() * nearest.toRotationMatrix() *
                  tool_now.linear();
  tool.translation() = target_world.point - tool.linear() * tool_axis.point;
  return tool;
}

Plan planAlign(const Scene& scene, const AlignRequest& request, const PartialOptions& options) {
  const auto t0 = Clock::now();
  const Body& body = requireBody(scene, request.part, "part", false);
  const Axis tool_axis = unitAxis(request.tool_axis, "tool_axis");
  const Axis part_axis = unitAxis(request.part_axis, "part_axis");
  if (!std::isfinite(request.standoff)) {
    throw InputError("", "standoff", "must be a finite distance in metres");
  }
  Plan plan = newPlan(scene, options);
  Cell c(scene, options);
  Axis target;
  const Eigen::Vector3d d_part = body.pose.linear() * part_axis.direction;
  target.point = body.pose * part_axis.point + request.standoff * d_part;
  target.direction = request.facing ? -d_part : d_part;
  const Pose tool_now = c.arm().toolPose(c.q);
  std::string last = "no rotation about the axis has a collision-free IK";
  for (int k = 0; k <= 2 * kTurns; ++k) {
    // 0, +15, -15, +30, -30 ... degrees from the nearest rotation.
    const double turn = (k % 2 == 1 ? 1.0 : -1.0) * ((k + 1) / 2) * kTurnStep;
    if (k == 2 * kTurns && std::abs(std::abs(turn) - kPi) < 1e-9) break;  // +180 == -180
    const Pose tool = alignedToolPose(tool_now, tool_axis, target, turn);
    std::string why;
    const std::vector<Eigen::VectorXd> at = branches(c, tool, c.q, &why);
    if (at.empty()) {
      last = "no IK at the aligned pose (turned " + fixed(turn * 180 / kPi, 0) + " deg): " + why;
      plan.rejected.push_back({"align", "turn " + fixed(turn * 180 / kPi, 0) + " deg", last});
      continue;
    }
    for (const Eigen::VectorXd& q_at : at) {
      const CollisionReport r = c.collision.check(q_at, c.opening, c.held);
      if (r.collision) {
        last = "the aligned arm collides (" + r.pairs.front().first + " / " +
               r.pairs.front().second + ")";
        continue;
      }
      std::string planner, path_why;
      std::optional<Path> path = gross(c, c.q, q_at, c.opening, c.held, &planner, &path_why);
      if (!path) {
        last = "no path to the aligned pose: " + path_why;
        continue;
      }
      plan.ops.push_back(moveOp(c, 0, "align", *path, planner, c.opening, c.held));
      finish(plan, t0, options);
      return plan;
    }
    plan.rejected.push_back({"align", "turn " + fixed(turn * 180 / kPi, 0) + " deg", last});
  }
  Plan out = failed(plan, "align", last);
  finish(out, t0, options);
  return out;
}

GraspReport partialGrasps(const Scene& scene, const std::string& part, const Task* task, int step,
                          const WorkcellPtr& model) {
  const Body& body = requireBody(scene, part, "part", true);
  GraspRequest request;
  request.part = body.geometry;
  request.part_name = part;
  request.part_pose = body.pose;
  request.gripper = scene.gripper;
  for (const Body& b : scene.bodies()) {
    if (b.name == part || b.role == BodyRole::Clutter || !b.geometry) continue;
    request.obstacles.push_back({b.name, b.geometry, b.pose, false});
  }
  if (task != nullptr) {
    const int k = step >= 0 ? step : stepPlacing(*task, part);
    if (k < 0 || k >= static_cast<int>(task->steps.size())) {
      throw InputError(task->source, "step",
                       step >= 0 ? "step " + std::to_string(step) + " is out of range (" +
                                       std::to_string(task->steps.size()) + " steps)"
                                 : "no step of the task places '" + part + "'");
    }
    if (task->steps[static_cast<std::size_t>(k)].place != part) {
      throw InputError(task->source, "step",
                       "step " + std::to_string(k) + " places '" +
                           task->steps[static_cast<std::size_t>(k)].place + "', not '" + part +
                           "'");
    }
    const SolveReport solved = solveStep(scene, *task, k);
    if (solved.status == SolveReport::Status::Inconsistent) {
      throw InputError(task->source, "steps[" + std::to_string(k) + "].relations",
                       "the relations are inconsistent: " + solved.conflict_reason);
    }
    const Gripper gripper(scene.gripper);
    for (GraspObstacle& o : backProject(scene, part, solved.pose_world, gripper.length()))
      request.obstacles.push_back(std::move(o));
  }
  const IkSolverPtr ik = model && model->fits(scene)
                             ? model->ik()
                             : IkSolver::create(loadSceneArm(scene, /*load_meshes=*/false));
  const Pose mount_inverse = scene.gripper.mount_pose.inverse();
  request.reachable = [&](const Pose& g) { return ik->solve(g * mount_inverse).ok(); };
  return planGrasps(request);
}

Pose graspApproachToolPose(const Scene& scene, const Grasp& grasp, const Pose& part_pose,
                           double pre_distance) {
  const Gripper gripper(scene.gripper);
  const Pose grip = part_pose * grasp.gripperPose(grasp.theta, scene.gripper) * gripper.gripPoint();
  Pose back = grip;
  back.translation() -= pre_distance * grip.linear().col(2);
  return back * gripper.gripPoint().inverse() * scene.gripper.mount_pose.inverse();
}

Plan planApproachToGrasp(const Scene& scene, const std::string& part, int grasp, const Task* task,
                         int step, const PartialOptions& options) {
  const auto t0 = Clock::now();
  const Body& body = requireBody(scene, part, "part", true);
  const GraspReport grasps = partialGrasps(scene, part, task, step, options.model);
  if (grasp < 0 || grasp >= static_cast<int>(grasps.grasps.size())) {
    throw InputError("", "grasp",
                     "grasp " + std::to_string(grasp) + " is out of range: '" + part + "' has " +
                         std::to_string(grasps.grasps.size()) + " candidate grasps (" +
                         std::to_string(grasps.valid_count) + " valid, 0 to " +
                         std::to_string(grasps.valid_count - 1) + ")");
  }
  Plan plan = newPlan(scene, options);
  if (task != nullptr) plan.task = task->source;
  const Grasp& g = grasps.grasps[static_cast<std::size_t>(grasp)];
  if (!g.valid) {
    Plan out = failed(plan, "grasp",
                      "grasp " + std::to_string(grasp) + " is not valid: " + toString(g.reason) +
                          (g.detail.empty() ? "" : " (" + g.detail + ")"));
    finish(out, t0, options);
    return out;
  }
  Cell c(scene, options);
  if (c.held) {
    Plan out = failed(plan, "grasp", "the gripper holds '" + c.held->name + "': put it down first");
    finish(out, t0, options);
    return out;
  }
  const double open = std::min(c.gripper.openingMax(), g.width + 0.01);
  const Pose tool = graspApproachToolPose(scene, g, body.pose, options.pre_distance);
  std::string why;
  const std::vector<Eigen::VectorXd> at = branches(c, tool, c.q, &why);
  std::string last = at.empty() ? "no IK at the approach pose: " + why : "";
  for (const Eigen::VectorXd& q_at : at) {
    const CollisionReport r = c.collision.check(q_at, open, std::nullopt);
    if (r.collision) {
      last = "the arm at the approach pose collides (" + r.pairs.front().first + " / " +
             r.pairs.front().second + ")";
      continue;
    }
    std::string planner, path_why;
    const std::optional<Path> path = gross(c, c.q, q_at, open, std::nullopt, &planner, &path_why);
    if (!path) {
      last = "no path to the approach pose: " + path_why;
      continue;
    }
    if (std::abs(open - c.opening) > 1e-9)
      plan.ops.push_back(gripperOp(PlanOp::Kind::Open, 0, open));
    plan.ops.push_back(moveOp(c, 0, "to the approach", *path, planner, open, std::nullopt));
    if (task != nullptr) {
      // The task step this grasp was chosen for (the plan file's record of the grasp).
      PlannedStep ps;
      ps.index = step >= 0 ? step : stepPlacing(*task, part);
      ps.part = part;
      ps.on = task->steps[static_cast<std::size_t>(ps.index)].on;
      ps.located_pose = body.pose;
      ps.grasp = grasp;
      ps.grasp_theta = g.theta;
      plan.task_steps.push_back(ps);
    }
    finish(plan, t0, options);
    return plan;
  }
  Plan out = failed(plan, "approach", last);
  finish(out, t0, options);
  return out;
}

Plan planToGoal(const Scene& scene, const Task& task, int step, bool release,
                const PartialOptions& options) {
  const auto t0 = Clock::now();
  if (task.steps.empty()) throw InputError(task.source, "steps", "the task has no steps");
  Plan plan = newPlan(scene, options);
  plan.task = task.source;
  const std::optional<std::string>& held = scene.held();
  int k = step;
  if (k < 0) {
    if (!held) {
      Plan out = failed(plan, "goal", "no part is held: take the part first");
      finish(out, t0, options);
      return out;
    }
    k = stepPlacing(task, *held);
    if (k < 0) {
      throw InputError(task.source, "steps", "no step of the task places '" + *held + "'");
    }
  }
  if (k >= static_cast<int>(task.steps.size())) {
    throw InputError(task.source, "step",
                     "step " + std::to_string(k) + " is out of range (" +
                         std::to_string(task.steps.size()) + " steps)");
  }
  const TaskStep& ts = task.steps[static_cast<std::size_t>(k)];
  requireBody(scene, ts.place, "steps[" + std::to_string(k) + "].place", true);
  const SolveReport solved = solveStep(scene, task, k);
  if (solved.status == SolveReport::Status::Inconsistent) {
    throw InputError(task.source, "steps[" + std::to_string(k) + "].relations",
                     "the relations are inconsistent: " + solved.conflict_reason);
  }
  if (held != ts.place) {
    Plan out =
        failed(plan, "goal",
               "step " + std::to_string(k) + " places '" + ts.place + "' but " +
                   (held ? "the gripper holds '" + *held + "'" : std::string("no part is held")));
    finish(out, t0, options);
    return out;
  }
  Cell c(scene, options);
  PlannedStep ps;
  ps.index = k;
  ps.part = ts.place;
  ps.on = ts.on;
  ps.final_pose = solved.pose_world;
  ps.located_pose = scene.body(ts.place).pose;
  if (auto problem = departIfTouching(c, k, plan.ops)) {
    Plan out = failed(plan, "goal", *problem);
    finish(out, t0, options);
    return out;
  }
  if (auto problem =
          placeHeld(c, k, solved.pose_world, release, "at the goal", "insert", plan.ops)) {
    Plan out = failed(plan, "goal", *problem);
    finish(out, t0, options);
    return out;
  }
  plan.task_steps.push_back(ps);
  finish(plan, t0, options);
  return plan;
}

Plan planPutDown(const Scene& scene, int placement, std::optional<double> phi,
                 const PartialOptions& options) {
  const auto t0 = Clock::now();
  if (phi && !std::isfinite(*phi)) throw InputError("", "phi", "must be a finite angle in radians");
  Plan plan = newPlan(scene, options);
  if (!scene.held()) {
    Plan out = failed(plan, "put-down", "no part is held: nothing to put down");
    finish(out, t0, options);
    return out;
  }
  const std::string part = *scene.held();
  const Body& body = scene.body(part);
  const std::vector<Placement> placements = computePlacements(*body.geometry, part);
  if (placement < 0 || placement >= static_cast<int>(placements.size())) {
    throw InputError("", "placement",
                     "placement " + std::to_string(placement) + " is out of range: '" + part +
                         "' has " + std::to_string(placements.size()) + " (0 to " +
                         std::to_string(static_cast<int>(placements.size()) - 1) + ")");
  }
  const Placement& pl = placements[static_cast<std::size_t>(placement)];
  if (!pl.stable) {
    Plan out = failed(plan, "put-down",
                      "placement " + std::to_string(placement) + " of '" + part +
                          "' is not stable (its centre of mass is " +
                          fixed(-pl.margin * 1000.0, 1) + " mm outside the face it would rest on)");
    finish(out, t0, options);
    return out;
  }
  const Eigen::Vector3d spot = regraspSpot(scene.regrasp_area);
  // The part resting there has every corner inside the area (a micrometre of slack for the
  // corners on the floor).
  const auto fits = [&](double at_phi) {
    const Pose pose = placementPose(pl, at_phi, spot);
    for (const Eigen::Vector3d& v : body.geometry->vertices()) {
      const Eigen::Vector3d w = pose * v;
      if ((w.array() < scene.regrasp_area.min.array() - 1e-6).any() ||
          (w.array() > scene.regrasp_area.max.array() + 1e-6).any())
        return false;
    }
    return true;
  };
  constexpr int kPhis = 36;
  std::vector<double> phis;
  if (phi) {
    const bool inside = fits(*phi);
    if (!inside) {
      Plan out =
          failed(plan, "put-down",
                 "at phi " + fixed(*phi * 180 / kPi, 1) + " deg '" + part + "' on placement " +
                     std::to_string(placement) + " does not fit in the regrasp area");
      finish(out, t0, options);
      return out;
    }
    phis.push_back(*phi);
  } else {
    for (int i = 0; i < kPhis; ++i) {
      if (fits(i * 2 * kPi / kPhis)) phis.push_back(i * 2 * kPi / kPhis);
    }
    if (phis.empty()) {
      Plan out = failed(plan, "put-down",
                        "'" + part + "' on placement " + std::to_string(placement) +
                            " fits in the regrasp area at no phi");
      finish(out, t0, options);
      return out;
    }
  }
  std::string last;
  Cell c(scene, options);
  const Eigen::VectorXd q_start = c.q;
  const double opening_start = c.opening;
  const std::optional<HeldPart> held_start = c.held;
  for (const double at_phi : phis) {
    // Each phi from the same start (the collision world's bodies are restored by placeHeld).
    c.q = q_start;
    c.opening = opening_start;
    c.held = held_start;
    std::vector<PlanOp> ops;
    if (auto problem = departIfTouching(c, 0, ops)) {
      Plan out = failed(plan, "put-down", *problem);
      finish(out, t0, options);
      return out;
    }
    const Pose target = placementPose(pl, at_phi, spot);
    const std::string where = "in the regrasp area";
    if (auto problem = placeHeld(c, 0, target, true, where, "down " + where, ops)) {
      last = "phi " + fixed(at_phi * 180 / kPi, 0) + " deg: " + *problem;
      plan.rejected.push_back(
          {"put-down", "phi " + fixed(at_phi * 180 / kPi, 0) + " deg", *problem});
      continue;
    }
    plan.ops = std::move(ops);
    finish(plan, t0, options);
    return plan;
  }
  Plan out = failed(plan, "put-down", last);
  finish(out, t0, options);
  return out;
}

ValidationReport validatePartialPlan(const Scene& scene, const Plan& plan, const Task* task,
                                     const ValidationOptions& options, const WorkcellPtr& model) {
  Task stand_in;
  if (task == nullptr) {
    // A one-step task with no relations: the per-step checks of a whole task are not this
    // plan's concern, and are dropped below.
    std::string part, other;
    for (const Body& b : scene.bodies()) {
      if (b.role == BodyRole::Part && part.empty()) {
        part = b.name;
      } else if (b.role != BodyRole::Clutter && other.empty()) {
        other = b.name;
      }
    }
    if (part.empty() || other.empty()) {
      throw InputError(scene.source, "bodies", "a partial plan needs a part and another body");
    }
    stand_in.source = "(partial plan)";
    TaskStep ts;
    ts.place = part;
    ts.on = other;
    stand_in.steps.push_back(ts);
  }
  ValidationReport report =
      validatePlan(model, scene, task != nullptr ? *task : stand_in, plan, options);
  std::vector<std::string> kept;
  for (const std::string& p : report.problems) {
    const bool task_level = p.rfind("task step ", 0) == 0;
    const bool no_ops = task_level && p.find(" has no operations") != std::string::npos;
    const bool ends_held = p.rfind("the plan ends with '", 0) == 0;
    if (ends_held || no_ops || (task == nullptr && task_level)) continue;
    kept.push_back(p);
  }
  report.problems = std::move(kept);
  report.ok = report.problems.empty();
  return report;
}

}  // namespace handey
