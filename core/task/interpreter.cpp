#include "core/task/interpreter.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <sstream>

#include "core/cell/workcell.hpp"
#include "core/collision/collision_world.hpp"
#include "core/collision/penetration.hpp"
#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/geometry/symmetry.hpp"
#include "core/perception/localizer.hpp"
#include "core/perception/map_quality.hpp"
#include "core/perception/occupancy.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/perception/second_look.hpp"
#include "core/planning/approach_planner.hpp"
#include "core/planning/back_projection.hpp"
#include "core/planning/grasp_planner.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/planning/time_parameterization.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/plan_building_internal.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/contacts.hpp"

namespace handey {
namespace {

using Clock = std::chrono::steady_clock;
using Path = std::vector<Eigen::VectorXd>;

// How far gross motions keep from the modelled boxes when they can (m).

// Why a candidate failed, to report it and try the next.
struct Failure {
  std::string stage;
  std::string reason;
};

// Everything a step plans with: the workspace of the world as the step finds it, and the
// same world with its boxes grown by kGrossMargin, where gross motions go first so that a part
// held a little off where it is believed still passes the table and the walls.
struct Cell : plan_building::Workspace {
  CollisionWorld padded;
  const InterpreterOptions& options;
  std::map<std::string, double>& timing;
  std::uint64_t next_seed;
  /// The plan's stop (the caller's, within the plan's budget), handed to every sub-stage.
  StopCondition stop;

  Cell(const WorkcellPtr& model, const Scene& scene, const InterpreterOptions& opts,
       std::map<std::string, double>& t)
      : Cell(model, model->stateOf(scene), scene, opts, t) {}
  Cell(const WorkcellPtr& model, const CellState& state, const Scene& scene,
       const InterpreterOptions& opts, std::map<std::string, double>& t)
      : Workspace(model, state, scene),
        padded(model->in(state, model->padded())),
        options(opts),
        timing(t),
        next_seed(opts.seed * 7919 + 17) {}

  // A body moved (a part located, put down): in the believed world and both collision worlds.
  void setPose(const std::string& body, const Pose& pose) {
    world.setPose(body, pose);
    collision.setBodyPose(body, pose);
    padded.setBodyPose(body, pose);
  }
};

std::optional<Path> linePath(const Cell& c, const Eigen::VectorXd& q0, const Pose& target) {
  return plan_building::toolLine(c.arm(), *c.ik, q0, target);
}

std::optional<Eigen::VectorXd> lineEnd(const Cell& c, const Eigen::VectorXd& q0,
                                       const Pose& target) {
  const std::optional<Path> path = linePath(c, q0, target);
  if (!path) return std::nullopt;
  return path->back();
}

PlanOp moveOp(const Cell& c, int step, const std::string& purpose, Path path,
              const std::string& planner, double opening, const std::optional<HeldPart>& held,
              std::vector<std::string> contacts = {}) {
  return plan_building::timedMove(step, purpose, std::move(path), planner, opening, held,
                                  std::move(contacts), c.vmax, c.amax);
}

PlanOp simpleOp(PlanOp::Kind kind, int step, const std::string& part = "") {
  PlanOp op;
  op.kind = kind;
  op.task_step = step;
  op.part = part;
  return op;
}

std::optional<std::string> checkPath(const Cell& c, const Path& path, double opening,
                                     const std::optional<HeldPart>& held,
                                     const std::vector<std::string>& ignore = {}) {
  return plan_building::firstCollision(c.collision, path, opening, held, ignore);
}

std::optional<Path> contactMove(const Cell& c, Path path, double opening,
                                const std::optional<HeldPart>& held,
                                const std::vector<std::string>& contacts, bool contact_at_end,
                                std::string* why, bool end_window = true) {
  return plan_building::contactMove(c.collision, c.world, std::move(path), opening, held, contacts,
                                    contact_at_end, why, end_window);
}

// A gross motion, timed into the Cell's "motion" stage.
std::optional<Path> gross(Cell& c, const Eigen::VectorXd& from, const Eigen::VectorXd& to,
                          double opening, const std::optional<HeldPart>& held, std::string* planner,
                          std::string* why) {
  const auto t0 = Clock::now();
  MotionRequest request;
  request.start = from;
  request.goal = to;
  request.opening = opening;
  request.held = held;
  request.time_limit_s = c.options.motion_time_limit_s;
  request.seed = c.next_seed++;
  request.stop = c.stop;
  // With the margin first, briefly; without it when the ends are in the margin or no path
  // keeps it.
  MotionRequest padded = request;
  padded.time_limit_s = 0.25 * request.time_limit_s;
  PlannedMotion m = planMotion(c.padded, padded);
  if (m.result.status != MotionStatus::Solved) m = planMotion(c.collision, request);
  c.timing["motion"] += msSince(t0);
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

// How high a picked part is lifted: its lowest point rises 1 cm above the highest thing the
// range finder saw within 10 cm of it (at least options.lift, at most 25 cm), so that the
// carried part leaves the clutter before any gross motion starts.
double liftHeight(const Cell& c, const std::string& part, const Pose& part_pose) {
  const Body& body = c.world.body(part);
  Eigen::AlignedBox3d footprint;
  for (const Eigen::Vector3d& v : body.geometry->vertices()) footprint.extend(part_pose * v);
  const double reach = 0.10;
  double top = -std::numeric_limits<double>::infinity();
  for (const auto& b : c.world.sensed.boxes) {
    if (b[3] < footprint.min().x() - reach || b[0] > footprint.max().x() + reach ||
        b[4] < footprint.min().y() - reach || b[1] > footprint.max().y() + reach) {
      continue;
    }
    top = std::max(top, b[5]);
  }
  const double needed = top + 0.01 - footprint.min().z();
  return std::clamp(needed, c.options.lift, std::max(c.options.lift, 0.25));
}

// Why each IK branch of a pick failed, summed up: the most telling reasons first (a collision,
// then a motion, then IK that breaks off along a line), with how many branches each stopped.
struct BranchProblems {
  std::vector<std::pair<std::string, int>> seen;
  void add(const std::string& problem) {
    for (auto& [text, n] : seen) {
      if (text == problem) {
        ++n;
        return;
      }
    }
    seen.emplace_back(problem, 1);
  }
  static int rank(const std::string& text) {
    if (text.find("hits") != std::string::npos) return 0;
    if (text.find("motion") != std::string::npos || text.find("lift") != std::string::npos)
      return 1;
    return 2;
  }
  std::string text() const {
    if (seen.empty()) return "every IK branch collides";
    std::vector<std::pair<std::string, int>> sorted = seen;
    std::stable_sort(sorted.begin(), sorted.end(),
                     [](const auto& a, const auto& b) { return rank(a.first) < rank(b.first); });
    std::string out;
    for (size_t k = 0; k < sorted.size(); ++k) {
      out += (k ? "; " : "") + sorted[k].first;
      if (seen.size() > 1 || sorted[k].second > 1) {
        out += " (" + std::to_string(sorted[k].second) + " IK branch" +
               (sorted[k].second > 1 ? "es" : "") + ")";
      }
    }
    return out;
  }
};

// Picking a part up: open, gross motion to where the approach starts, approach, close, affix,
// lift. The approach is the grasp-plane planner's path among the depth points when given,
// otherwise straight along the gripper's approach direction.
struct Pick {
  std::vector<PlanOp> ops;
  Eigen::VectorXd q_end;
  HeldPart held;
  double opening = 0.0;  // closed on the part
};

std::optional<Pick> pick(Cell& c, int step, const Eigen::VectorXd& q_start, double opening_now,
                         const std::string& part, const Pose& part_pose,
                         const Pose& gripper_in_part, double width,
                         const std::vector<Eigen::Vector3d>* points, Failure* fail) {
  const double open = std::min(c.gripper.openingMax(), width + 0.01);
  const double closed = c.gripper.clampOpening(width);
  const Pose grasp_world = part_pose * gripper_in_part;
  // Grip-point frames from where the approach starts to the grasp.
  std::vector<Pose> approach;
  if (points != nullptr) {
    ApproachRequest rq;
    rq.stop = c.stop;
    rq.gripper = c.world.gripper;
    rq.points = *points;
    rq.grasp = grasp_world * c.gripper.gripPoint();
    rq.opening = open;
    rq.region = c.world.v_area;
    // The gross motion to the approach's start avoids what the sensor saw: the approach need
    // not start at the V-area's boundary, 10 cm back is enough.
    rq.max_retreat = 0.10;
    rq.seed = c.next_seed++;
    const ApproachReport a = planApproach(rq);
    if (!a.ok) {
      *fail = {"approach", a.stage.reason};
      return std::nullopt;
    }
    // Every 10 mm of the planned path, and its ends.
    Eigen::Vector3d last = a.path.front().translation();
    approach.push_back(a.path.front());
    for (size_t k = 1; k + 1 < a.path.size(); ++k) {
      if ((a.path[k].translation() - last).norm() >= 0.01) {
        approach.push_back(a.path[k]);
        last = a.path[k].translation();
      }
    }
    approach.push_back(a.path.back());
  } else {
    Pose back = grasp_world * c.gripper.gripPoint();
    back.translation() -= c.options.pre_distance * back.linear().col(2);
    approach = {back, grasp_world * c.gripper.gripPoint()};
  }
  const Pose grip_inverse = c.gripper.gripPoint().inverse();
  // Configurations along the approach, backwards from the grasp on each IK branch.
  const IkSolutions at_grasp = c.ik->solve(c.toolAt(grasp_world));
  if (!at_grasp.ok()) {
    *fail = {"grasp", "no IK at the grasp: " + at_grasp.reason};
    return std::nullopt;
  }
  CollisionQuery free_query;
  std::string last_problem = "every IK branch collides";
  // What each IK branch ran into: the failure names the most telling (a collision or a motion
  // over a branch that merely breaks off).
  BranchProblems problems;
  for (const IkJoints& branch : at_grasp.solutions) {
    if (!last_problem.empty() && last_problem != "every IK branch collides") {
      problems.add(last_problem);
    }
    last_problem.clear();
    Path joints{Eigen::VectorXd(branch)};
    bool ok = true;
    for (int k = static_cast<int>(approach.size()) - 2; k >= 0 && ok; --k) {
      const std::optional<Eigen::VectorXd> q =
          lineEnd(c, joints.back(), c.toolAt(approach[static_cast<size_t>(k)] * grip_inverse));
      if (!q) {
        ok = false;
        last_problem = "no continuous IK along the approach";
        break;
      }
      joints.push_back(*q);
    }
    if (!ok) continue;
    std::reverse(joints.begin(), joints.end());
    if (auto problem = checkPath(c, joints, open, std::nullopt)) {
      last_problem = "approach: " + *problem;
      continue;
    }
    // Gross motion to the approach's start, opened first.
    std::string planner, why;
    const std::optional<Path> to_start =
        gross(c, q_start, joints.front(), open, std::nullopt, &planner, &why);
    if (!to_start) {
      last_problem = "motion to the approach: " + why;
      continue;
    }
    Pick p;
    if (std::abs(opening_now - open) > 1e-9) {
      PlanOp o = simpleOp(PlanOp::Kind::Open, step);
      o.opening = open;
      p.ops.push_back(o);
    }
    p.ops.push_back(moveOp(c, step, "to the approach", *to_start, planner, open, std::nullopt));
    p.ops.push_back(moveOp(c, step, "approach", joints, "approach", open, std::nullopt));
    PlanOp close = simpleOp(PlanOp::Kind::Close, step);
    close.opening = closed;
    p.ops.push_back(close);
    const Eigen::VectorXd q_grasp = joints.back();
    p.held = HeldPart{part, c.arm().toolPose(q_grasp).inverse() * part_pose};
    PlanOp affix = simpleOp(PlanOp::Kind::Affix, step, part);
    affix.held_in_tool = p.held.in_tool;
    p.ops.push_back(affix);
    // Lift straight up, the part leaving what it rests on and rising above what was seen
    // around it (lower when the arm cannot reach that high in a straight line).
    std::optional<Path> up_path;
    for (double height = liftHeight(c, part, part_pose); !up_path; height *= 0.5) {
      height = std::max(height, c.options.lift);
      Pose up = c.arm().toolPose(q_grasp);
      up.translation().z() += height;
      up_path = linePath(c, q_grasp, up);
      if (height <= c.options.lift) break;
    }
    if (!up_path) {
      last_problem = "no continuous IK lifting the part";
      continue;
    }
    const std::vector<std::string> support = touchingBodies(c.world, part, part_pose);
    std::string lift_why;
    const std::optional<Path> lift =
        contactMove(c, *up_path, closed, p.held, support, false, &lift_why);
    if (!lift) {
      last_problem = "lift: " + lift_why;
      continue;
    }
    p.ops.push_back(moveOp(c, step, "lift", *lift, "line", closed, p.held, support));
    p.ops.back().contact_end = PlanOp::ContactEnd::First;
    p.q_end = up_path->back();
    p.opening = closed;
    return p;
  }
  if (!last_problem.empty()) problems.add(last_problem);
  *fail = {"grasp", problems.text()};
  return std::nullopt;
}

// Putting the held part down at `target` (world): gross motion above it, straight down,
// open, unfix, straight back up.
struct Place {
  std::vector<PlanOp> ops;
  Eigen::VectorXd q_end;
  double opening = 0.0;
};

std::optional<Place> place(Cell& c, int step, const Eigen::VectorXd& q_start, const HeldPart& held,
                           double closed, double open, const Pose& target,
                           const std::string& purpose, Failure* fail) {
  const Pose tool_at = target * held.in_tool.inverse();
  const IkSolutions at = c.ik->solve(tool_at);
  if (!at.ok()) {
    *fail = {"place", "no IK " + purpose + ": " + at.reason};
    return std::nullopt;
  }
  const std::vector<std::string> contacts = touchingBodies(c.world, held.name, target);
  CollisionQuery query;
  query.all_pairs = true;
  // Free, or touching only where the part is put (the held part against `contacts`).
  std::string blocked;
  const auto freeAt = [&](const Eigen::VectorXd& q_at) {
    const CollisionReport r = c.collision.check(q_at, closed, held, query);
    for (const auto& [a, b] : r.pairs) {
      if (a != held.name || std::find(contacts.begin(), contacts.end(), b) == contacts.end()) {
        blocked = a + " / " + b;
        return false;
      }
    }
    return true;
  };
  std::string last_problem = "every IK branch collides " + purpose;
  // The descent starts clear of what the part will touch (a channel's walls taller than the
  // usual pre-distance).
  const double descent =
      plan_building::descentHeight(c.world, held.name, target, contacts, c.options.pre_distance);
  // Branches nearest the start first.
  std::vector<IkJoints> branches = at.solutions;
  std::sort(branches.begin(), branches.end(), [&](const IkJoints& a, const IkJoints& b) {
    return (Eigen::VectorXd(a) - q_start).norm() < (Eigen::VectorXd(b) - q_start).norm();
  });
  for (const IkJoints& branch : branches) {
    const Eigen::VectorXd q_at(branch);
    if (!freeAt(q_at)) {
      last_problem = "every IK branch collides " + purpose + " (" + blocked + ")";
      continue;
    }
    // Straight up from the place in two pieces: the last kGuardedInsert, which the part
    // covers as a slow guarded move into contact, and the rest, down which it comes first.
    Pose above = tool_at, near = tool_at;
    above.translation().z() += descent;
    near.translation().z() += plan_building::kGuardedInsert;
    const std::optional<Path> near_path = linePath(c, q_at, near);
    const std::optional<Path> rest =
        near_path ? linePath(c, near_path->back(), above) : std::nullopt;
    if (!near_path || !rest) {
      last_problem = "no continuous IK above the place " + purpose;
      continue;
    }
    std::optional<Path> up_path = near_path;
    up_path->insert(up_path->end(), rest->begin() + 1, rest->end());
    const std::optional<Eigen::VectorXd> q_above = up_path->back();
    std::string why;
    // Down along the walls it may touch, then into contact.
    const std::optional<Path> down = contactMove(c, Path(rest->rbegin(), rest->rend()), closed,
                                                 held, contacts, false, &why, false);
    if (!down) {
      last_problem = "going down " + purpose + ": " + why;
      continue;
    }
    const std::optional<Path> insert = contactMove(c, Path(near_path->rbegin(), near_path->rend()),
                                                   closed, held, contacts, true, &why);
    if (!insert) {
      last_problem = "inserting " + purpose + ": " + why;
      continue;
    }
    std::string planner;
    const std::optional<Path> to_above = gross(c, q_start, *q_above, closed, held, &planner, &why);
    if (!to_above) {
      last_problem = "motion " + purpose + ": " + why;
      continue;
    }
    // Back up with the gripper open and the part left in place.
    const Pose left = c.arm().toolPose(q_at) * held.in_tool;
    c.setPose(held.name, left);
    const std::optional<Path> up =
        checkPath(c, *up_path, open, std::nullopt) ? std::nullopt : up_path;
    if (!up) {
      last_problem = "retreat " + purpose + " collides";
      continue;
    }
    Place p;
    p.ops.push_back(moveOp(c, step, "above " + purpose, *to_above, planner, closed, held));
    p.ops.push_back(moveOp(c, step, "down " + purpose, *down, "line", closed, held, contacts));
    p.ops.back().contact_end = PlanOp::ContactEnd::None;
    p.ops.push_back(plan_building::timedMove(step, "insert " + purpose, *insert, "guarded", closed,
                                             held, contacts, plan_building::kGuardedSpeed * c.vmax,
                                             plan_building::kGuardedSpeed * c.amax));
    p.ops.back().contact_end = PlanOp::ContactEnd::Last;
    PlanOp o = simpleOp(PlanOp::Kind::Open, step);
    o.opening = open;
    p.ops.push_back(o);
    PlanOp unfix = simpleOp(PlanOp::Kind::Unfix, step, held.name);
    unfix.pose = left;
    p.ops.push_back(unfix);
    p.ops.push_back(moveOp(c, step, "retreat", *up, "line", open, std::nullopt));
    p.q_end = *q_above;
    p.opening = open;
    c.world.setPose(held.name, left);
    return p;
  }
  *fail = {"place", last_problem};
  return std::nullopt;
}

double opsDuration(const std::vector<PlanOp>& ops) {
  double d = 0.0;
  for (const PlanOp& op : ops) {
    if (op.kind == PlanOp::Kind::Move && !op.times.empty()) d += op.times.back();
  }
  return d;
}

// Smallest clearance (m, capped at 5 cm) over the moves' waypoints.
double opsClearance(const CollisionWorld& world, const std::vector<PlanOp>& ops) {
  CollisionQuery q;
  q.want_clearance = true;
  q.clearance_limit = 0.05;
  double least = q.clearance_limit;
  for (const PlanOp& op : ops) {
    if (op.kind != PlanOp::Kind::Move || !op.contacts.empty()) continue;
    std::optional<HeldPart> held;
    if (!op.part.empty()) held = HeldPart{op.part, op.held_in_tool};
    for (const Eigen::VectorXd& w : op.path) {
      least = std::min(least, world.check(w, op.opening, held, q).clearance);
    }
  }
  return least;
}

// A goal pose through one of the part's symmetries, and how far it turns the part from how it
// lies: the tilt of its vertical (a flip is the costliest) and the whole rotation.
struct GoalOption {
  Pose pose = Pose::Identity();
  double tilt = 0.0;
  double angle = 0.0;
};

// Goal poses of the same solid, those that turn the part least first.
std::vector<GoalOption> equivalentGoals(const Pose& goal, const Pose& located,
                                        const std::vector<Pose>& symmetries) {
  std::vector<GoalOption> out;
  for (const Pose& t : symmetries.empty() ? std::vector<Pose>{Pose::Identity()} : symmetries) {
    GoalOption o;
    o.pose = goal * t;
    const Eigen::Matrix3d r = o.pose.linear() * located.linear().transpose();
    o.tilt = std::acos(std::clamp(r(2, 2), -1.0, 1.0));
    o.angle = Eigen::AngleAxisd(r).angle();
    bool repeated = false;
    for (const GoalOption& other : out) {
      repeated = repeated || rotationDistance(other.pose, o.pose) < 1e-6;
    }
    if (!repeated) out.push_back(o);
  }
  std::stable_sort(out.begin(), out.end(), [](const GoalOption& a, const GoalOption& b) {
    if (std::abs(a.tilt - b.tilt) > 1e-3) return a.tilt < b.tilt;
    return a.angle < b.angle - 1e-6;
  });
  return out;
}

// Goals (of those that tilt the part least) whose direct grasps are tried before a regrasp.
constexpr size_t kDirectGoals = 4;
// Regrasp sequences carried out (past their first pick) before the interpreter gives up,
// first picks that fail, and the symmetric goals (those that turn the part least) searched
// for them (README).
constexpr int kRegraspAttempts = 16;
constexpr int kRegraspStartFailures = 48;
constexpr size_t kRegraspGoals = 8;

// A key for a gripper pose in the part's frame (to 0.1 mm and 1e-4 rad).
std::string poseKey(const Pose& pose) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(4);
  const Eigen::Matrix<double, 3, 4> m = pose.matrix().topRows<3>();
  for (int i = 0; i < 12; ++i) out << m(i % 3, i / 3) << ",";
  return out.str();
}

// One way to do a step: its operations and what they cost.
struct Candidate {
  std::vector<PlanOp> ops;
  Eigen::VectorXd q_end;
  double opening = 0.0;
  int grasp = -1;
  double theta = 0.0;
  Pose goal = Pose::Identity();  // the goal pose reached (one of the symmetric ones)
  double duration = 0.0, clearance = 0.0;
  int regrasps = 0;
};

struct RegraspOutcome {
  std::optional<Candidate> candidate;
  std::string stage = "regrasp";    // where it failed, when none
  std::string reason;               // why none, when none
  std::vector<Rejection> rejected;  // each sequence tried and why it failed
  bool cancelled = false;
};

std::string degrees(double radians) {
  std::ostringstream out;
  out << std::lround(radians * 180.0 / M_PI) << " deg";
  return out.str();
}

std::string handText(int grasp, double theta) {
  return "grasp " + std::to_string(grasp) + " at " + degrees(theta);
}

// " (with B, C)": the bodies the arm, the gripper and the part hit most where the graph's
// grasps put them holding the part at `part_world` (IK-reachable samples only).
std::string blockersAt(const Cell& cell, const RegraspGraph& graph, const Pose& part_world) {
  std::map<std::string, int> hits;
  CollisionQuery query;
  query.all_pairs = true;
  // What the part rests on or is pressed against there is no obstacle to it.
  const std::vector<std::string> support = touchingBodies(cell.world, graph.part(), part_world);
  for (const Grasp& g : graph.grasps()) {
    for (int t = 0; t < graph.thetaCount(); t += 3) {
      const Pose tool =
          cell.toolAt(part_world * g.gripperPose(graph.thetaAt(t), cell.world.gripper));
      const IkSolutions ik = cell.ik->solve(tool);
      if (!ik.ok()) continue;
      const HeldPart held{graph.part(), tool.inverse() * part_world};
      const CollisionReport r =
          cell.collision.check(Eigen::VectorXd(ik.solutions.front()), g.width, held, query);
      for (const auto& [a, b] : r.pairs) {
        const bool resting =
            a == graph.part() && std::find(support.begin(), support.end(), b) != support.end();
        if (!resting) ++hits[b];
      }
    }
  }
  std::vector<std::pair<int, std::string>> order;
  for (const auto& [name, n] : hits) order.emplace_back(-n, name);
  std::sort(order.begin(), order.end());
  std::string out;
  for (size_t k = 0; k < order.size() && k < 3; ++k) {
    out += (k ? ", " : " (with ") + order[k].second;
  }
  return out.empty() ? out : out + ")";
}

// The regrasp sequences of the graph, best first (fewest regrasps, then least arm motion, over
// every symmetric goal), carried out until one works: the pick among the clutter, each
// put-down and pick-up in the regrasp area, the placement at the goal. What fails is left out
// of the next search (the start hand state and its neighbours, the put-down or pick-up at that
// placement and phi, the hand state at that goal), kRegraspAttempts times at most.
RegraspOutcome carryOutRegrasp(Cell& cell, int step, const Eigen::VectorXd& q0, double opening0,
                               const std::string& part, const Pose& located,
                               const std::vector<GoalOption>& all_goals, const RegraspGraph& graph,
                               const std::vector<Eigen::Vector3d>& points, int tried_direct,
                               const std::function<bool()>& cancelled) {
  RegraspOutcome out;
  const GripperSpec& spec = cell.world.gripper;
  const auto graspPose = [&](const GraspChoice& c) {
    return graph.grasps()[static_cast<size_t>(c.grasp)].gripperPose(c.theta, spec);
  };
  const auto widthOf = [&](const GraspChoice& c) {
    return graph.grasps()[static_cast<size_t>(c.grasp)].width;
  };
  const auto t_sets = Clock::now();
  RegraspQuery base;
  base.stop = cell.stop;
  base.start_pose = located;
  const std::vector<GraspChoice> start_choices = regraspChoicesAt(
      graph, cell.collision, *cell.ik, located, std::optional<double>(base.start_clearance));
  const std::vector<GoalOption> goals(
      all_goals.begin(), all_goals.begin() + std::min(all_goals.size(), kRegraspGoals));
  std::vector<std::vector<GraspChoice>> goal_choices;
  for (const GoalOption& g : goals) {
    goal_choices.push_back(
        regraspChoicesAt(graph, cell.collision, *cell.ik, g.pose, std::optional<double>()));
  }
  cell.timing["regrasp"] += msSince(t_sets);
  std::vector<std::vector<RegraspQuery::Hand>> goal_excluded(goals.size());
  // Causes no sequence can get round, named first.
  if (std::all_of(goal_choices.begin(), goal_choices.end(),
                  [](const std::vector<GraspChoice>& c) { return c.empty(); })) {
    out.stage = "grasp";
    out.reason = "the assembly blocks all " + std::to_string(graph.grasps().size()) +
                 " grasps at the goal: every grasp the arm reaches there collides" +
                 blockersAt(cell, graph, goals.front().pose);
    return out;
  }
  if (start_choices.empty()) {
    out.stage = "grasp";
    out.reason = "no grasp picks " + part + " up where it lies: of its " +
                 std::to_string(graph.grasps().size()) +
                 " grasps, none has a collision-free arm configuration" +
                 blockersAt(cell, graph, located);
    return out;
  }
  if (!graph.anyPlacementFits()) {
    const AxisBox& area = cell.world.regrasp_area;
    out.reason = "the regrasp area is too small for " + part + ": none of its " +
                 std::to_string(graph.placements().size()) + " placements fits in its " +
                 shortMillimetres(area.size().x()) + " x " + shortMillimetres(area.size().y()) +
                 " x " + shortMillimetres(area.size().z()) +
                 (graph.placementUse().empty() ? std::string()
                                               : " (" + graph.placementUse().front().reason + ")");
    return out;
  }
  std::string first_reason;
  const std::string direct =
      tried_direct == 0 ? std::string("no grasp permits the assembly")
                        : "none of the " + std::to_string(tried_direct) + " grasps tried works";
  // Picks that fail at once (no IK along the approach of that hand state) are cheap: they
  // have a budget of their own.
  int start_failures = 0;
  for (int attempt = 0, carried = 0;
       carried < kRegraspAttempts && start_failures < kRegraspStartFailures; ++attempt) {
    if (cancelled()) {
      out.cancelled = true;
      return out;
    }
    // The best sequence left over every goal.
    const auto t_search = Clock::now();
    std::optional<RegraspPlan> rp;
    size_t goal_index = 0;
    for (size_t gi = 0; gi < goals.size(); ++gi) {
      RegraspQuery query = base;
      query.goal_pose = goals[gi].pose;
      query.start_choices = &start_choices;
      query.goal_choices = &goal_choices[gi];
      query.excluded_goal_hands = goal_excluded[gi];
      const RegraspPlan found = planRegrasp(graph, cell.collision, *cell.ik, query);
      if (found.status == RegraspPlan::Status::Impossible) {
        if (gi == 0 && first_reason.empty()) first_reason = found.stage.reason;
        continue;
      }
      if (!rp || found.steps.size() < rp->steps.size() ||
          (found.steps.size() == rp->steps.size() &&
           found.joint_motion < rp->joint_motion - 1e-9)) {
        rp = found;
        goal_index = gi;
      }
    }
    cell.timing["regrasp"] += msSince(t_search);
    if (!rp) break;
    const Pose& goal = goals[goal_index].pose;
    std::string name = "sequence " + std::to_string(attempt + 1) + " (" +
                       handText(rp->start.grasp, rp->start.theta);
    for (const RegraspStep& rs : rp->steps) {
      name += ", placement " + std::to_string(rs.placement) + " at " + degrees(rs.phi) + ", " +
              handText(rs.pick_up.grasp, rs.pick_up.theta);
    }
    name += goals.size() > 1 ? ", goal " + std::to_string(goal_index + 1) + ")" : ")";

    // Carried out from where the step starts.
    cell.setPose(part, located);
    Failure fail;
    std::optional<Pick> p = pick(cell, step, q0, opening0, part, located, graspPose(rp->start),
                                 widthOf(rp->start), &points, &fail);
    if (!p) {
      ++start_failures;
      out.rejected.push_back({"regrasp", name, "picking " + part + " up: " + fail.reason});
      // The neighbouring turns of that grasp approach the same way: left out too.
      for (int d = -2; d <= 2; ++d) {
        base.excluded_start_hands.push_back(
            {rp->start.grasp, rp->start.theta + d * graph.resolution()});
      }
      continue;
    }
    ++carried;
    Candidate cand;
    cand.regrasps = static_cast<int>(rp->steps.size());
    cand.ops = p->ops;
    double open = std::min(cell.gripper.openingMax(), widthOf(rp->start) + 0.01);
    bool ok = true;
    for (size_t s = 0; s < rp->steps.size() && ok; ++s) {
      const RegraspStep& rs = rp->steps[s];
      const std::string where = "in the regrasp area (" + std::to_string(s + 1) + ")";
      // Released where the maps hold it, `lift` above the table (it drops that much).
      Pose release = rs.part_world;
      release.translation().z() += graph.options().lift;
      const std::optional<Place> down =
          place(cell, step, p->q_end, p->held, p->opening, open, release, where, &fail);
      if (!down) {
        out.rejected.push_back(
            {"regrasp", name, "putting " + part + " down " + where + ": " + fail.reason});
        base.excluded_rests.push_back(
            {rs.placement, rs.phi, {rs.put_down.grasp, rs.put_down.theta}});
        ok = false;
        break;
      }
      cand.ops.insert(cand.ops.end(), down->ops.begin(), down->ops.end());
      open = std::min(cell.gripper.openingMax(), widthOf(rs.pick_up) + 0.01);
      p = pick(cell, step, down->q_end, down->opening, part, release, graspPose(rs.pick_up),
               widthOf(rs.pick_up), nullptr, &fail);
      if (!p) {
        out.rejected.push_back(
            {"regrasp", name, "picking " + part + " up again " + where + ": " + fail.reason});
        base.excluded_rests.push_back({rs.placement, rs.phi, {rs.pick_up.grasp, rs.pick_up.theta}});
        ok = false;
        break;
      }
      cand.ops.insert(cand.ops.end(), p->ops.begin(), p->ops.end());
    }
    if (!ok) continue;
    const std::optional<Place> fin =
        place(cell, step, p->q_end, p->held, p->opening, open, goal, "at the goal", &fail);
    if (!fin) {
      out.rejected.push_back({"regrasp", name, "placing " + part + " at the goal: " + fail.reason});
      goal_excluded[goal_index].push_back({rp->goal.grasp, rp->goal.theta});
      continue;
    }
    cand.ops.insert(cand.ops.end(), fin->ops.begin(), fin->ops.end());
    cand.q_end = fin->q_end;
    cand.opening = fin->opening;
    cand.grasp = rp->goal.grasp;
    cand.theta = rp->goal.theta;
    cand.goal = goal;
    cand.duration = opsDuration(cand.ops);
    cell.setPose(part, located);
    cand.clearance = opsClearance(cell.collision, cand.ops);
    out.candidate = std::move(cand);
    return out;
  }
  if (out.rejected.empty()) {
    out.reason = direct + ", and no regrasp sequence exists: " + first_reason;
  } else {
    out.reason = direct + ", and none of the " + std::to_string(out.rejected.size()) +
                 " regrasp sequences tried could be carried out";
    for (const Rejection& r : out.rejected) out.reason += "; " + r.candidate + ": " + r.reason;
  }
  return out;
}

// How far the arm reaches: the largest distance of its tool from the first link's origin over
// sampled configurations (seeded), and that origin.
struct Reach {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;
};

Reach armReach(const ArmModel& arm) {
  Reach r;
  r.center = arm.linkPoses(Eigen::VectorXd::Zero(arm.dof())).front().translation();
  std::mt19937_64 rng(7);
  Eigen::VectorXd q(arm.dof());
  for (int k = 0; k < 4000; ++k) {
    for (int j = 0; j < arm.dof(); ++j) {
      std::uniform_real_distribution<double> u(arm.joints()[static_cast<size_t>(j)].lower,
                                               arm.joints()[static_cast<size_t>(j)].upper);
      q[j] = u(rng);
    }
    r.radius = std::max(r.radius, (arm.toolPose(q).translation() - r.center).norm());
  }
  return r;
}

std::string metres(double v) { return fixed(v, 2) + " m"; }

// Causes a step fails for whatever the range finder shows, found before it looks: a part no
// grasp of the gripper can hold, a goal no grasp reaches. The grasps are the part's geometric
// candidates (no obstacles), their rotations every 15 degrees.
std::optional<Failure> geometricCause(const Scene& world, const std::string& part,
                                      const std::vector<GoalOption>& goals,
                                      const ArmModelPtr& arm) {
  const Body& body = world.body(part);
  GraspRequest request;
  request.part = body.geometry;
  request.part_name = part;
  request.gripper = world.gripper;
  request.range_step = 15.0 * M_PI / 180.0;
  const GraspReport report = planGrasps(request);
  double narrowest = std::numeric_limits<double>::infinity();
  int wide = 0, held = 0;
  for (const Grasp& g : report.grasps) {
    if (g.reason == GraspRejection::TooWide) {
      ++wide;
      narrowest = std::min(narrowest, g.width);
    }
    if (g.valid) ++held;
  }
  if (held == 0 && wide > 0) {
    return Failure{"grasp", part +
                                " is too wide for the gripper: its narrowest pair of opposite "
                                "faces is " +
                                shortMillimetres(narrowest) + " apart, the gripper opens " +
                                shortMillimetres(world.gripper.opening_max)};
  }
  if (held == 0) return std::nullopt;  // the grasp stage says why (no opposite faces...)
  const IkSolverPtr ik = IkSolver::create(arm);
  const Pose mount_inverse = world.gripper.mount_pose.inverse();
  const Eigen::Vector3d centre =
      arm->linkPoses(Eigen::VectorXd::Zero(arm->dof())).front().translation();
  double nearest = std::numeric_limits<double>::infinity();  // tool distance from the base
  for (const GoalOption& goal : goals) {
    for (const Grasp& g : report.grasps) {
      if (!g.valid) continue;
      for (const AngleInterval& range : g.range) {
        for (double theta = range.lo; theta <= range.hi + 1e-9; theta += request.range_step) {
          const Pose tool = goal.pose * g.gripperPose(theta, world.gripper) * mount_inverse;
          if (ik->solve(tool).ok()) return std::nullopt;
          nearest = std::min(nearest, (tool.translation() - centre).norm());
        }
      }
    }
  }
  const Reach reach = armReach(*arm);  // only now: it costs a few thousand poses
  if (nearest > reach.radius) {
    return Failure{"goal", "no IK for any grasp at the goal: out of reach by " +
                               metres(nearest - reach.radius) + " (the tool would be " +
                               metres(nearest) + " from the arm's base, which reaches " +
                               metres(reach.radius) + ")"};
  }
  return Failure{"goal",
                 "no IK for any grasp at the goal: within the arm's reach, but no grasp's "
                 "orientation there is reachable"};
}

// A valid grasp turned within its range, that the arm reaches where the part lies and that
// holds the part at a goal with a collision-free arm.
struct GoalAwareGrasp {
  size_t goal = 0;   // index into the direct goals
  size_t index = 0;  // in its goal's grasp report
  Grasp grasp;       // theta set to the turn found
  double approach_z = 0.0;
};

// Every valid grasp of the reports at every turn of its range (every 15 degrees) that reaches
// the part where it lies and holds it at the goal (IK, the arm, gripper and part free but for
// what the part touches there), the most downward approach first; turns whose pick was already
// made are left out.
std::vector<GoalAwareGrasp> graspsForBothEnds(
    const Cell& c, const std::string& part, const Pose& located, const std::vector<Pose>& goals,
    const std::vector<GraspReport>& reports,
    const std::map<std::string, std::optional<Pick>>& picks) {
  std::vector<GoalAwareGrasp> out;
  const double step = 15.0 * M_PI / 180.0;
  CollisionQuery query;
  query.all_pairs = true;
  for (size_t gi = 0; gi < goals.size() && gi < reports.size(); ++gi) {
    const std::vector<std::string> contacts = touchingBodies(c.world, part, goals[gi]);
    for (size_t j = 0; j < reports[gi].grasps.size(); ++j) {
      const Grasp& g = reports[gi].grasps[j];
      if (!g.valid) continue;
      for (const AngleInterval& range : g.range) {
        for (double theta = range.lo; theta <= range.hi + 1e-9; theta += step) {
          const Pose in_part = g.gripperPose(theta, c.world.gripper);
          if (picks.count(poseKey(in_part))) continue;
          if (!c.ik->solve(c.toolAt(located * in_part)).ok()) continue;
          const Pose tool_goal = c.toolAt(goals[gi] * in_part);
          const IkSolutions at_goal = c.ik->solve(tool_goal);
          const HeldPart held{part, tool_goal.inverse() * goals[gi]};
          bool free = false;
          for (const IkJoints& branch : at_goal.solutions) {
            const CollisionReport r =
                c.collision.check(Eigen::VectorXd(branch), g.width, held, query);
            free = std::all_of(r.pairs.begin(), r.pairs.end(), [&](const auto& pair) {
              return pair.first == part &&
                     std::find(contacts.begin(), contacts.end(), pair.second) != contacts.end();
            });
            if (free) break;
          }
          if (!free) continue;
          GoalAwareGrasp a;
          a.goal = gi;
          a.index = j;
          a.grasp = g;
          a.grasp.theta = theta;
          a.approach_z = (located * in_part).linear().col(2).z();
          out.push_back(a);
        }
      }
    }
  }
  std::stable_sort(out.begin(), out.end(), [](const GoalAwareGrasp& a, const GoalAwareGrasp& b) {
    return a.approach_z < b.approach_z;
  });
  return out;
}

}  // namespace

Plan planTask(const Scene& scene, const Task& task, const InterpreterOptions& options,
              const std::string& scene_path, const std::string& task_path) {
  return planTask(nullptr, scene, task, options, scene_path, task_path);
}

Plan planTask(const WorkcellPtr& model, const Task& task, const InterpreterOptions& options,
              const std::string& scene_path, const std::string& task_path) {
  HANDEY_REQUIRE(model != nullptr, "no workcell model to plan in");
  return planTask(model, model->scene(), task, options, scene_path, task_path);
}

namespace {

// What planTask does, a method per job: where A goes (1), the depth map and where A is in it
// (2, 3), what else the map shows, the grasps tried directly (4), the regrasp (5), and the
// independent check (6). A method that fails records the failure in the plan and returns
// false (or nothing); run() then returns the plan as it stands.
class TaskPlanner {
 public:
  TaskPlanner(WorkcellPtr model, const Scene& scene, const Task& task,
              const InterpreterOptions& options, Clock::time_point t_total)
      : model_(std::move(model)),
        scene_(scene),
        task_(task),
        options_(options),
        t_total_(t_total),
        stop_(options.time_limit_s > 0.0 ? options.stop.within(options.time_limit_s)
                                         : options.stop),
        world_(scene),
        arm_model_(model_->armPtr()),
        q_(sceneConfiguration(world_, *arm_model_)),
        opening_(model_->gripper().clampOpening(world_.state.gripper_opening)) {}

  Plan run(const std::string& scene_path, const std::string& task_path, double model_ms) {
    plan_.scene = scene_path;
    plan_.task = task_path;
    plan_.seed = options_.seed;
    plan_.scene_fingerprint = sceneFingerprint(scene_);
    plan_.task_fingerprint = taskFingerprint(task_);
    timing_["model"] = model_ms;
    for (int k = 0; k < static_cast<int>(task_.steps.size()); ++k) {
      if (!planStep(k)) return plan_;
    }
    plan_.status = Plan::Status::Ok;
    for (const PlanOp& op : plan_.ops) {
      if (op.kind != PlanOp::Kind::Move) continue;
      plan_.metrics.duration_s += op.times.back();
      for (size_t i = 0; i + 1 < op.path.size(); ++i) {
        plan_.metrics.joint_travel += (op.path[i + 1] - op.path[i]).norm();
      }
    }
    validate();
    return plan_;
  }

 private:
  // What one step has found so far, handed from job to job.
  struct Step {
    int k = 0;
    std::string part;
    PlannedStep planned;
    SolveReport solved;
    bool has_v_area = false;
    std::optional<DepthMap> map;
    PlanOp sense;
    std::vector<GoalOption> goals;        // the goal through the part's symmetries, as located
    std::vector<Eigen::Vector3d> points;  // what the approach keeps its distance from
    std::vector<Pose> direct_goals;       // the goals the grasps are tried for directly
    int tried = 0;                        // picks tried directly (the regrasp counts on)
  };

  void finish() {
    timing_["total"] = msSince(t_total_);
    for (const char* stage : {"model", "relations", "sense", "locate", "occupancy", "grasps",
                              "motion", "regrasp", "validate", "total"}) {
      plan_.timing_ms.emplace_back(stage, timing_[stage]);
    }
  }
  std::string ranOut() const {
    if (options_.time_limit_s <= 0.0) return std::string("the plan's deadline passed");
    char limit[32];
    std::snprintf(limit, sizeof(limit), "%g", options_.time_limit_s);
    return "the time limit of " + std::string(limit) + " s ran out";
  }
  // A stage the stop ended mid-search fails for that, not for want of a solution.
  bool failAt(const std::string& stage, const std::string& reason) {
    plan_.status = Plan::Status::Failed;
    plan_.failed_stage = stage;
    plan_.failure_reason = reason;
    if (stage != "cancelled" && stage != "timeout" && stop_.stopNow()) {
      const bool by_token = stop_.status() == StageStatus::Cancelled;
      plan_.failed_stage = by_token ? "cancelled" : "timeout";
      plan_.failure_reason = (by_token ? std::string("cancelled") : ranOut()) + " during " + stage +
                             " (" + reason + ")";
    }
    plan_.ops.clear();
    failed_ = true;
    finish();
    return false;
  }
  // Checked between stages (and between regrasp attempts), and handed to every stage: the
  // cancel token first, then the deadline.
  bool cancelled() const { return stop_.stopNow(); }
  bool failStopped(const std::string& when) {
    if (stop_.status() == StageStatus::Cancelled) return failAt("cancelled", "cancelled " + when);
    return failAt("timeout", ranOut() + " " + when);
  }
  void stage(const std::string& name, int step) const {
    if (options_.progress) options_.progress(name, step);
  }
  static std::string at(int k) { return "at step " + std::to_string(k); }

  bool planStep(int k) {
    Step s;
    s.k = k;
    const TaskStep& ts = task_.steps[static_cast<size_t>(k)];
    s.part = ts.place;
    s.planned.index = k;
    s.planned.part = s.part;
    s.planned.on = ts.on;
    if (!whereAGoes(s) || !senseAndLocate(s)) return false;
    seeClutter(s);
    if (cancelled()) return failStopped(at(k));
    stage("grasps", k);
    const auto t0 = Clock::now();
    Cell cell(model_, world_, options_, timing_);
    cell.stop = stop_;
    std::optional<Candidate> best = directly(s, cell, t0);
    if (failed_) return false;
    if (!best) {
      best = byRegrasp(s, cell);
      if (!best) return false;
    }
    commit(s, *best);
    return true;
  }

  // 1. Where A goes, and what no map can change, said first: a goal that is taken, a part too
  // wide to hold, a goal out of reach, a part not in the V-area.
  bool whereAGoes(Step& s) {
    const int k = s.k;
    const std::string& part = s.part;
    if (cancelled()) return failStopped("before step " + std::to_string(k));
    stage("relations", k);
    auto t0 = Clock::now();
    s.solved = solveStep(world_, task_, k);
    timing_["relations"] += msSince(t0);
    if (s.solved.status == SolveReport::Status::Inconsistent) {
      // The operator's statement cannot hold: bad input, not a planning failure.
      throw InputError(task_.source, "steps[" + std::to_string(k) + "].relations",
                       "the relations of step " + std::to_string(k) +
                           " are inconsistent: " + s.solved.conflict_reason);
    }
    s.planned.final_pose = s.solved.pose_world;
    // The goal itself must be free: A there may touch its neighbours, not overlap them.
    for (const std::string& other : touchingBodies(world_, part, s.planned.final_pose)) {
      const Body& b = world_.body(other);
      const double depth =
          penetrationDepth(*world_.body(part).geometry, s.planned.final_pose, *b.geometry, b.pose);
      if (depth > 0.001) {
        return failAt("goal", part + " at its goal overlaps " + other + " by " +
                                  shortMillimetres(depth) + ": the place is taken");
      }
    }
    const Pose& believed = world_.body(part).pose;
    const std::vector<GoalOption> scene_goals = equivalentGoals(
        s.solved.pose_world, believed, symmetryTransforms(*world_.body(part).geometry));
    t0 = Clock::now();
    const std::optional<Failure> cause = geometricCause(world_, part, scene_goals, arm_model_);
    timing_["relations"] += msSince(t0);
    if (cause) return failAt(cause->stage, cause->reason);
    // The range finder looks for A in the V-area only (paper, section 3). A scene without one
    // (an empty box) has the whole map searched for A, not known to rest on the table, and no
    // occupancy model (the plan's sensed.note says so).
    const Eigen::Vector3d va_size = world_.v_area.size();
    s.has_v_area =
        va_size.allFinite() && va_size.x() > 0.0 && va_size.y() > 0.0 && va_size.z() > 0.0;
    if (s.has_v_area) {
      Eigen::AlignedBox3d box;
      for (const Eigen::Vector3d& v : world_.body(part).geometry->vertices())
        box.extend(believed * v);
      const AxisBox& va = world_.v_area;
      const double dx = std::max({0.0, va.min.x() - box.max().x(), box.min().x() - va.max.x()});
      const double dy = std::max({0.0, va.min.y() - box.max().y(), box.min().y() - va.max.y()});
      if (dx > 0.0 || dy > 0.0) {
        return failAt("locate", part + " is outside the V-area: where the scene has it, it lies " +
                                    shortMillimetres(std::hypot(dx, dy)) +
                                    " from it, and the range finder looks for it only there");
      }
    }
    return true;
  }

  // 2. A depth map, 3. where A is in it.
  bool senseAndLocate(Step& s) {
    const int k = s.k;
    const std::string& part = s.part;
    if (cancelled()) return failStopped(at(k));
    stage("sense", k);
    auto t0 = Clock::now();
    const CameraModel camera = CameraModel::fromRangeFinder(world_.range_finder);
    s.map.emplace(camera);
    if (k == 0 && options_.depth) {
      *s.map = *options_.depth;
    } else {
      RangeSimOptions sim;
      sim.seed = options_.seed + static_cast<std::uint64_t>(k);
      *s.map = renderDepth(world_, camera, sim);
    }
    const DepthMap& map = *s.map;
    // A map from outside (a file) must show the table where the scene has it: beyond the
    // limits the camera's calibration and the scene disagree, and nothing planned from the map
    // would land where it should.
    std::string calibration;
    if (k == 0 && options_.depth) {
      const TableCheck table = checkTable(map, world_);
      if (table.refuse) {
        return failAt("sense", "the depth map disagrees with the scene: " + table.message);
      }
      if (table.warn) calibration = "calibration: " + table.message + ".";
    }
    timing_["sense"] += msSince(t0);
    stage("locate", k);
    t0 = Clock::now();
    LocateOptions locate;
    locate.stop = stop_;
    locate.noise_sigma = std::max(world_.range_finder.noise_sigma, 5e-4);
    locate.seed = options_.seed;
    locate.use_region = s.has_v_area;
    locate.region = {world_.v_area.min, world_.v_area.max};
    locate.resting_on_support = s.has_v_area;
    const Localizer& localizer = model_->localizer(part);
    const LocateReport found = localizer.locate(map, locate);
    timing_["locate"] += msSince(t0);
    if (!found.found) {
      return failAt("locate", part + " not found in the depth map: " + found.stage.reason);
    }
    PlannedStep& planned = s.planned;
    planned.located_note = calibration;
    planned.located_pose = found.best.model_in_world;
    planned.located_score = found.best.score;
    // Poses the map cannot tell from the answer: said in the plan, with the turn of a second
    // look that would (the plan itself takes the localizer's best).
    if (!found.alternatives.empty() && s.has_v_area) {
      const std::vector<Pose> candidates = lookCandidates(found);
      const int distinct = distinctPoses(candidates, localizer.symmetries());
      planned.located_alternatives = distinct - 1;
      if (distinct > 1) {
        const SecondLookPlan look =
            planSecondLook(localizer, candidates, map.camera(),
                           lookOptionsFor(world_, localizer, map, locate.region, candidates.front(),
                                          model_->ik()));
        planned.located_note +=
            (planned.located_note.empty() ? "" : " ") + std::to_string(distinct) +
            " distinct poses of " + part +
            " explain the depth map as well; the plan takes the localizer's best. " +
            (look.informative ? "A second look (" + look.turn +
                                    " before the range finder, one the arm reaches) would "
                                    "tell them apart: handey-cli locate prints it."
                              : "No turn the arm can show would tell them apart.");
      }
    }
    s.sense = simpleOp(PlanOp::Kind::Sense, k, part);
    s.sense.purpose = "locate " + part;
    s.sense.pose = planned.located_pose;
    s.sense.score = found.best.score;
    world_.setPose(part, planned.located_pose);
    world_.state.q.assign(q_.data(), q_.data() + q_.size());
    s.goals = equivalentGoals(s.solved.pose_world, planned.located_pose, localizer.symmetries());
    return true;
  }

  // What else the map shows: the clutter, an obstacle for every motion of this step.
  void seeClutter(Step& s) {
    const int k = s.k;
    stage("occupancy", k);
    const auto t0 = Clock::now();
    OccupancyOptions occupancy;
    occupancy.noise_sigma = world_.range_finder.noise_sigma;
    occupancy.located = {s.part};
    occupancy.source = k == 0 && options_.depth
                           ? std::string("the given depth map")
                           : "the simulated range finder (seed " +
                                 std::to_string(options_.seed + static_cast<std::uint64_t>(k)) +
                                 ")";
    world_.sensed = buildOccupancy(*s.map, world_, occupancy);
    s.planned.sensed = world_.sensed;
    timing_["occupancy"] += msSince(t0);
  }

  // 4. Grasps that permit the assembly, tried in order, for the goal poses (through the part's
  // symmetries) that turn the part least from how it lies. Nothing when none works (or when
  // stopped: the plan then records it).
  std::optional<Candidate> directly(Step& s, Cell& cell, Clock::time_point t0) {
    const int k = s.k;
    const std::string& part = s.part;
    const PlannedStep& planned = s.planned;
    const Body& body = world_.body(part);
    double floor_z = std::numeric_limits<double>::infinity();  // what the part rests on
    for (const Eigen::Vector3d& v : body.geometry->vertices()) {
      floor_z = std::min(floor_z, (planned.located_pose * v).z());
    }
    const Pose mount_inverse = cell.mount_inverse;
    const auto graspsFor = [&](const Pose& goal) {
      GraspRequest request;
      request.stop = stop_;
      request.part = body.geometry;
      request.part_name = part;
      request.part_pose = planned.located_pose;
      request.gripper = world_.gripper;
      for (const Body& b : world_.bodies()) {
        if (b.name == part || b.role == BodyRole::Clutter || !b.geometry) continue;
        request.obstacles.push_back({b.name, b.geometry, b.pose, false});
      }
      for (GraspObstacle& o : backProject(world_, part, goal, cell.gripper.length())) {
        request.obstacles.push_back(std::move(o));
      }
      request.reachable = [&](const Pose& g) { return cell.ik->solve(g * mount_inverse).ok(); };
      request.floor_z = floor_z;
      return planGrasps(request);
    };
    const std::vector<GoalOption>& goals = s.goals;
    for (const GoalOption& g : goals) {
      if (g.tilt <= goals.front().tilt + 1e-3 && s.direct_goals.size() < kDirectGoals) {
        s.direct_goals.push_back(g.pose);
      }
    }
    std::vector<GraspReport> reports;
    for (const Pose& goal : s.direct_goals) reports.push_back(graspsFor(goal));
    timing_["grasps"] += msSince(t0);
    for (const Grasp& g : reports.front().grasps) {
      if (!g.valid) {
        plan_.rejected.push_back(
            {"grasp",
             "grasp (edge " + std::to_string(g.edge) + ", face " + std::to_string(g.face) + ")",
             std::string(toString(g.reason)) + (g.detail.empty() ? "" : " (" + g.detail + ")")});
      }
    }
    // The approach keeps its distance from what the map shows above the support; the support
    // itself (what the occupancy model takes for it) is the collision world's to check, so
    // that the finger tips may come down to kFingertipClearance above it.
    {
      const double above = floor_z + occupancyTolerance(world_.range_finder.noise_sigma);
      for (const Eigen::Vector3d& p : depthMapPoints(*s.map, 2)) {
        if (p.z() >= above) s.points.push_back(p);
      }
    }

    std::optional<Candidate> best;
    // A pick does not depend on the goal: made once per grasp, whichever goal it serves.
    std::map<std::string, std::optional<Pick>> picks;
    std::map<std::string, Failure> pick_failures;
    stage("motion", k);
    // One grasp (at its theta) tried for one goal: the pick (made once), the placement.
    const auto tryGrasp = [&](size_t gi_goal, size_t index, const Grasp& g,
                              const std::string& name) {
      const Pose& goal = s.direct_goals[gi_goal];
      cell.setPose(part, planned.located_pose);
      const Pose in_part = g.gripperPose(g.theta, world_.gripper);
      const std::string key = poseKey(in_part);
      if (!picks.count(key)) {
        Failure fail;
        picks[key] = pick(cell, k, q_, opening_, part, planned.located_pose, in_part, g.width,
                          &s.points, &fail);
        pick_failures[key] = fail;
        ++s.tried;
      }
      const std::optional<Pick>& p = picks[key];
      if (!p) {
        if (gi_goal == 0) {
          plan_.rejected.push_back({pick_failures[key].stage, name, pick_failures[key].reason});
        }
        return;
      }
      const double open = std::min(cell.gripper.openingMax(), g.width + 0.01);
      Failure fail;
      const std::optional<Place> pl =
          place(cell, k, p->q_end, p->held, p->opening, open, goal, "at the goal", &fail);
      if (!pl) {
        plan_.rejected.push_back({fail.stage, name, fail.reason});
        return;
      }
      Candidate cand;
      cand.ops = p->ops;
      cand.ops.insert(cand.ops.end(), pl->ops.begin(), pl->ops.end());
      cand.q_end = pl->q_end;
      cand.opening = pl->opening;
      cand.grasp = static_cast<int>(index);
      cand.theta = g.theta;
      cand.goal = goal;
      cand.duration = opsDuration(cand.ops);
      cell.setPose(part, planned.located_pose);
      cand.clearance = opsClearance(cell.collision, cand.ops);
      // Cost: duration, then clearance (a millisecond apart counts as equal).
      if (!best || cand.duration < best->duration - 1e-3 ||
          (std::abs(cand.duration - best->duration) <= 1e-3 && cand.clearance > best->clearance)) {
        best = std::move(cand);
      }
    };
    const auto graspName = [](size_t gi, const Grasp& g, size_t gi_goal) {
      return "grasp " + std::to_string(gi) + " (edge " + std::to_string(g.edge) + ", face " +
             std::to_string(g.face) + ")" +
             (gi_goal > 0 ? " at goal " + std::to_string(gi_goal + 1) + " of its symmetries" : "");
    };
    for (size_t gi_goal = 0; gi_goal < s.direct_goals.size(); ++gi_goal) {
      const std::vector<Grasp> tries = graspsToTry(reports[gi_goal], options_.grasp_tries);
      for (size_t gi = 0; gi < tries.size(); ++gi) {
        if (cancelled()) {
          failStopped(at(k));
          return std::nullopt;
        }
        tryGrasp(gi_goal, gi, tries[gi], graspName(gi, tries[gi], gi_goal));
      }
    }
    // None of the first grasps at their most downward turn: every valid grasp at every turn of
    // its range whose arm holds the part at the goal too, most downward approach first (a part
    // lying on its side taken from above and set down upright by a side grasp).
    if (!best) {
      const auto t_goal = Clock::now();
      const std::vector<GoalAwareGrasp> both =
          graspsForBothEnds(cell, part, planned.located_pose, s.direct_goals, reports, picks);
      timing_["grasps"] += msSince(t_goal);
      for (size_t n = 0; n < both.size() && n < 2 * static_cast<size_t>(options_.grasp_tries);
           ++n) {
        if (cancelled()) {
          failStopped(at(k));
          return std::nullopt;
        }
        tryGrasp(both[n].goal, both[n].index, both[n].grasp,
                 graspName(both[n].index, both[n].grasp, both[n].goal) + " at " +
                     degrees(both[n].grasp.theta));
      }
    }
    return best;
  }

  // 5. No grasp works: regrasp through the regrasp area, sequences carried out in turn.
  std::optional<Candidate> byRegrasp(Step& s, Cell& cell) {
    const int k = s.k;
    const std::string& part = s.part;
    const Pose& located = s.planned.located_pose;
    stage("regrasp", k);
    RegraspCache local;
    RegraspCache& cache = options_.regrasp_cache != nullptr ? *options_.regrasp_cache : local;
    cell.setPose(part, located);
    const auto t_graph = Clock::now();
    const RegraspGraphPtr graph = cache.get(cell.world, part, cell.collision, *cell.ik);
    timing_["regrasp"] += msSince(t_graph);
    const std::function<bool()> stopped = [this] { return cancelled(); };
    RegraspOutcome outcome = carryOutRegrasp(cell, k, q_, opening_, part, located, s.goals, *graph,
                                             s.points, s.tried, stopped);
    // No sequence, or none carried out: the denser graph, with the grasps moved along their
    // edges too (a part on its side held higher above the table), before giving up.
    if (!outcome.candidate && !outcome.cancelled && outcome.stage == "regrasp" &&
        graph->anyPlacementFits()) {
      for (const Rejection& r : outcome.rejected) plan_.rejected.push_back(r);
      RegraspOptions denser;
      denser.along_edge = true;
      const auto t_dense = Clock::now();
      const RegraspGraphPtr dense = cache.get(cell.world, part, cell.collision, *cell.ik, denser);
      timing_["regrasp"] += msSince(t_dense);
      cell.setPose(part, located);
      outcome = carryOutRegrasp(cell, k, q_, opening_, part, located, s.goals, *dense, s.points,
                                s.tried, stopped);
    }
    for (const Rejection& r : outcome.rejected) plan_.rejected.push_back(r);
    if (outcome.cancelled) {
      failStopped(at(k));
      return std::nullopt;
    }
    if (!outcome.candidate) {
      failAt(outcome.stage, outcome.reason);
      return std::nullopt;
    }
    return outcome.candidate;
  }

  // The step's choice into the plan, and the world the next step starts from: A where it was
  // put, the arm where it stopped.
  void commit(Step& s, const Candidate& best) {
    PlannedStep& planned = s.planned;
    planned.final_pose = best.goal;
    planned.grasp = best.grasp;
    planned.grasp_theta = best.theta;
    planned.regrasps = best.regrasps;
    planned.cost_duration = best.duration;
    planned.cost_clearance = best.clearance;
    plan_.ops.push_back(s.sense);
    plan_.ops.insert(plan_.ops.end(), best.ops.begin(), best.ops.end());
    plan_.task_steps.push_back(planned);
    world_.setPose(s.part, planned.final_pose);
    for (const PlanOp& op : best.ops) {
      if (op.kind == PlanOp::Kind::Unfix) world_.setPose(op.part, op.pose);
    }
    q_ = best.q_end;
    opening_ = best.opening;
    world_.state.q.assign(q_.data(), q_.data() + q_.size());
    world_.state.gripper_opening = opening_;
  }

  // 6. Checked independently before it is returned.
  void validate() {
    stage("validate", static_cast<int>(task_.steps.size()) - 1);
    const auto t_validate = Clock::now();
    ValidationOptions check;
    check.stop = stop_;
    const ValidationReport checked = validatePlan(model_, scene_, task_, plan_, check);
    timing_["validate"] += msSince(t_validate);
    if (!checked.ok) {
      for (const std::string& problem : checked.problems)
        plan_.rejected.push_back({"validate", "plan", problem});
      const std::string first = checked.problems.front();
      failAt("validate", "the plan does not pass validation: " + first);
      return;
    }
    plan_.metrics.min_clearance = checked.min_clearance;
    finish();
  }

  const WorkcellPtr model_;
  const Scene& scene_;
  const Task& task_;
  const InterpreterOptions& options_;
  const Clock::time_point t_total_;
  const StopCondition stop_;
  Plan plan_;
  std::map<std::string, double> timing_;
  Scene world_;  // the world as each step leaves it
  const ArmModelPtr arm_model_;
  Eigen::VectorXd q_;
  double opening_;
  bool failed_ = false;  // failAt has recorded why
};

}  // namespace

Plan planTask(const WorkcellPtr& hint, const Scene& scene, const Task& task,
              const InterpreterOptions& options, const std::string& scene_path,
              const std::string& task_path) {
  const auto t_total = Clock::now();
  requireKnownRobotState(scene);
  // Built here only when the caller has no model the scene is a state of: its time is the
  // "model" stage, part of the total.
  const WorkcellPtr model = Workcell::forScene(scene, hint);
  const double model_ms = msSince(t_total);
  if (task.steps.empty()) throw InputError(task.source, "steps", "the task has no steps");
  for (size_t k = 0; k < task.steps.size(); ++k) {
    const std::string& part = task.steps[k].place;
    const Body* body = scene.findBody(part);
    if (body == nullptr || body->role != BodyRole::Part) {
      throw InputError(task.source, "steps[" + std::to_string(k) + "].place",
                       body == nullptr ? "no part named '" + part + "' in the scene"
                                       : "'" + part + "' is not a part (role part)");
    }
  }
  TaskPlanner planner(model, scene, task, options, t_total);
  return planner.run(scene_path, task_path, model_ms);
}

}  // namespace handey
