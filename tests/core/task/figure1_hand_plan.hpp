#pragma once
// A plan of the Figure-1 task made by hand for the validator and execution tests, without the
// interpreter: a valid grasp of A (grasp planner with B back-projected), IK along straight
// Cartesian lines for the approach, depart, insertion and retreat, planMotion for the two
// gross motions, times from the trapezoidal parameterization.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <string>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/planning/back_projection.hpp"
#include "core/planning/grasp_planner.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/plan.hpp"
#include "core/task/solve_step.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey::test {

struct HandPlan {
  std::string scene_path;
  std::string task_path;
  Scene scene;
  Task task;
  Plan plan;
  Pose goal = Pose::Identity();  ///< A's final pose from the relations
  double width = 0.0;            ///< the grasp's width (the close op's opening)
  bool ok = false;               ///< false: no grasp gave a plan (see why)
  std::string why;
};

namespace hand_plan {

/// The IK branch nearest to `near`; false when the pose has none.
inline bool nearestIk(const IkSolver& ik, const Pose& tool, const Eigen::VectorXd& near,
                      Eigen::VectorXd& q) {
  IkSolutions sols;
  ik.solve(tool, near, sols);
  if (!sols.ok()) return false;
  double best = 1e300;
  for (const IkJoints& s : sols.solutions) {
    const double d = (Eigen::VectorXd(s) - near).norm();
    if (d < best) {
      best = d;
      q = s;
    }
  }
  return true;
}

/// Joint waypoints along the straight tool line from `from` to `to` (both poses of the tool
/// link), starting at q_start (which must reach `from`).
inline bool cartesianLine(const IkSolver& ik, const Eigen::VectorXd& q_start, const Pose& from,
                          const Pose& to, int pieces, std::vector<Eigen::VectorXd>& path) {
  path = {q_start};
  const Eigen::Quaterniond qa(from.linear()), qb(to.linear());
  for (int i = 1; i <= pieces; ++i) {
    const double s = static_cast<double>(i) / pieces;
    Pose p = Pose::Identity();
    p.linear() = qa.slerp(s, qb).toRotationMatrix();
    p.translation() = (1 - s) * from.translation() + s * to.translation();
    Eigen::VectorXd q;
    if (!nearestIk(ik, p, path.back(), q)) return false;
    if ((q - path.back()).cwiseAbs().maxCoeff() > 0.3) return false;  // a branch jump
    path.push_back(q);
  }
  return true;
}

inline Pose shifted(const Eigen::Vector3d& by, const Pose& pose) {
  Pose p = pose;
  p.translation() += by;
  return p;
}

inline PlanOp moveOp(const ArmModel& arm, const std::vector<Eigen::VectorXd>& path,
                     const std::string& purpose, double opening, const std::string& part = "",
                     const Pose& held_in_tool = Pose::Identity(),
                     const std::vector<std::string>& contacts = {}) {
  PlanOp op;
  op.kind = PlanOp::Kind::Move;
  op.purpose = purpose;
  op.path = path;
  op.times = parameterizeTrapezoidal(path, velocityLimits(arm), accelerationLimits(arm)).times;
  op.planner = "line";
  op.opening = opening;
  op.part = part;
  op.held_in_tool = held_in_tool;
  op.contacts = contacts;
  return op;
}

inline PlanOp gripperOp(PlanOp::Kind kind, double opening) {
  PlanOp op;
  op.kind = kind;
  op.opening = opening;
  return op;
}

}  // namespace hand_plan

/// Builds the plan; `ok` says whether it worked.
inline HandPlan makeFigure1HandPlan() {
  using namespace hand_plan;
  HandPlan out;
  out.scene_path = modelPath("scenes/figure1.scene.json");
  out.task_path = modelPath("tasks/figure1.task.json");
  out.scene = loadScene(out.scene_path);
  out.task = loadTask(out.task_path);
  const Scene& scene = out.scene;
  CollisionWorld world = makeCollisionWorld(scene);
  const ArmModel& arm = world.arm();
  const IkSolverPtr ik = IkSolver::create(world.armPtr());
  const Gripper gripper(scene.gripper);
  const Pose mount_inverse = scene.gripper.mount_pose.inverse();
  out.goal = solveStep(scene, out.task, 0).pose_world;
  const Body& a = scene.body("A");
  const Body& b = scene.body("B");

  GraspRequest request;
  request.part = a.geometry;
  request.part_name = "A";
  request.part_pose = a.pose;
  request.gripper = scene.gripper;
  for (const Body& body : scene.bodies()) {
    if (body.name == "A" || body.role == BodyRole::Clutter) continue;
    request.obstacles.push_back({body.name, body.geometry, body.pose, false});
  }
  for (GraspObstacle& o : backProject(scene, "A", out.goal, gripper.length())) {
    request.obstacles.push_back(std::move(o));
  }
  request.reachable = [&](const Pose& g) { return ik->solve(g * mount_inverse).ok(); };
  const GraspReport grasps = planGrasps(request);

  const double open = gripper.openingMax();
  const Eigen::VectorXd home = sceneConfiguration(scene, arm);
  // Out of B's channel: up, along the channel away from its end wall, a little off its wall.
  const Eigen::Vector3d insert_dir =
      (b.pose.linear() * Eigen::Vector3d(0.3, 0.06, 1.0)).normalized();
  for (size_t gi = 0; gi < grasps.grasps.size(); ++gi) {
    const Grasp& g = grasps.grasps[gi];
    if (!g.valid) continue;
    const Pose g_in_part = g.gripperPose(g.theta, scene.gripper);
    const Pose tool_pick = a.pose * g_in_part * mount_inverse;
    const Pose tool_goal = out.goal * g_in_part * mount_inverse;
    const Eigen::Vector3d approach_pick = (a.pose * g_in_part).linear().col(2);
    const Eigen::Vector3d approach_goal = (out.goal * g_in_part).linear().col(2);
    const Pose pre_pick = shifted(-0.05 * approach_pick, tool_pick);
    const Pose lift = shifted(Eigen::Vector3d(0, 0, 0.05), tool_pick);
    const Pose pre_goal = shifted(0.05 * insert_dir, tool_goal);
    const Pose retreat = shifted(-0.05 * approach_goal, tool_goal);

    Eigen::VectorXd q_pre, q_pregoal;
    std::vector<Eigen::VectorXd> approach, depart, insert, away;
    if (!nearestIk(*ik, pre_pick, home, q_pre)) continue;
    if (!cartesianLine(*ik, q_pre, pre_pick, tool_pick, 10, approach)) continue;
    const Eigen::VectorXd q_grasp = approach.back();
    if (!cartesianLine(*ik, q_grasp, tool_pick, lift, 10, depart)) continue;
    if (!nearestIk(*ik, pre_goal, depart.back(), q_pregoal)) continue;
    if (!cartesianLine(*ik, q_pregoal, pre_goal, tool_goal, 16, insert)) continue;
    const Eigen::VectorXd q_goal = insert.back();
    if (!cartesianLine(*ik, q_goal, tool_goal, retreat, 10, away)) continue;

    const Pose held_in_tool = arm.toolPose(q_grasp).inverse() * a.pose;
    const HeldPart held{"A", held_in_tool};
    MotionRequest to_pick;
    to_pick.start = home;
    to_pick.goal = q_pre;
    to_pick.opening = open;
    to_pick.time_limit_s = 2.0;
    const PlannedMotion gross1 = planMotion(world, to_pick);
    if (!gross1.result.solved()) {
      out.why += "grasp " + std::to_string(gi) + ": " + gross1.result.stage.reason + "; ";
      continue;
    }
    MotionRequest to_goal = to_pick;
    to_goal.start = depart.back();
    to_goal.goal = q_pregoal;
    to_goal.opening = g.width;
    to_goal.held = held;
    const PlannedMotion gross2 = planMotion(world, to_goal);
    if (!gross2.result.solved()) {
      out.why += "grasp " + std::to_string(gi) + ": held: " + gross2.result.stage.reason + "; ";
      continue;
    }
    // The short moves near the parts, with the bodies they may touch left out.
    MotionRequest near;
    near.opening = open;
    near.ignore_bodies = {};
    if (firstCollidingSegment(world, approach, near) >= 0) {
      out.why += "grasp " + std::to_string(gi) + ": approach collides; ";
      continue;
    }
    near.opening = g.width;
    near.held = held;
    near.ignore_bodies = {"table"};
    if (firstCollidingSegment(world, depart, near) >= 0) {
      out.why += "grasp " + std::to_string(gi) + ": depart collides; ";
      continue;
    }
    near.ignore_bodies = {"B"};
    if (firstCollidingSegment(world, insert, near) >= 0) {
      out.why += "grasp " + std::to_string(gi) + ": insert collides; ";
      continue;
    }
    // Released, the fingers open a little and back out along the approach.
    const double release = std::min(open, g.width + 0.01);
    near.opening = release;
    near.held.reset();
    near.ignore_bodies.clear();
    world.setBodyPose("A", out.goal);
    const bool retreat_free = firstCollidingSegment(world, away, near) < 0;
    world.setBodyPose("A", a.pose);
    if (!retreat_free) {
      out.why += "grasp " + std::to_string(gi) + ": retreat collides; ";
      continue;
    }

    Plan& plan = out.plan;
    plan.status = Plan::Status::Ok;
    plan.scene = out.scene_path;
    plan.task = out.task_path;
    plan.scene_fingerprint = sceneFingerprint(scene);
    PlannedStep step;
    step.part = "A";
    step.on = "B";
    step.final_pose = out.goal;
    step.located_pose = a.pose;
    step.grasp = static_cast<int>(gi);
    step.grasp_theta = g.theta;
    plan.task_steps = {step};
    PlanOp sense;
    sense.kind = PlanOp::Kind::Sense;
    sense.part = "A";
    sense.pose = a.pose;
    sense.score = 1.0;
    plan.ops.push_back(sense);
    plan.ops.push_back(moveOp(arm, gross1.timed.points, "to the V-area", open));
    plan.ops.push_back(moveOp(arm, approach, "approach", open));
    plan.ops.push_back(gripperOp(PlanOp::Kind::Close, g.width));
    PlanOp affix;
    affix.kind = PlanOp::Kind::Affix;
    affix.part = "A";
    affix.held_in_tool = held_in_tool;
    plan.ops.push_back(affix);
    plan.ops.push_back(moveOp(arm, depart, "depart", g.width, "A", held_in_tool, {"table"}));
    plan.ops.push_back(moveOp(arm, gross2.timed.points, "to the goal", g.width, "A", held_in_tool));
    plan.ops.push_back(moveOp(arm, insert, "insert", g.width, "A", held_in_tool, {"B"}));
    plan.ops.push_back(gripperOp(PlanOp::Kind::Open, release));
    PlanOp unfix;
    unfix.kind = PlanOp::Kind::Unfix;
    unfix.part = "A";
    unfix.pose = arm.toolPose(q_goal) * held_in_tool;
    plan.ops.push_back(unfix);
    plan.ops.push_back(moveOp(arm, away, "retreat", release));
    for (const PlanOp& op : plan.ops) {
      if (op.kind == PlanOp::Kind::Move) {
        plan.metrics.duration_s += op.times.back();
        plan.metrics.joint_travel += jointPathLength(op.path);
      }
    }
    out.width = g.width;
    out.ok = true;
    return out;
  }
  out.why += "no valid grasp worked";
  return out;
}

}  // namespace handey::test
