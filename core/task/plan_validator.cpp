#include "core/task/plan_validator.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <optional>

#include "core/cell/workcell.hpp"
#include "core/collision/collision_world.hpp"
#include "core/common/contract.hpp"
#include "core/common/digest.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/geometry/symmetry.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/contact_rule.hpp"
#include "core/task/solve_step.hpp"

namespace handey {
namespace {

// Continuity of joints (rad), openings and poses in the tool frame (m) between operations.
constexpr double kJointMatch = 1e-6;
constexpr double kOpeningMatch = 1e-6;
constexpr double kInToolMatch = 1e-6;
// How much wider and narrower than the closing width the fingers are probed at an affix.
constexpr double kGripProbe = 0.002;
constexpr double kRangeSlack = 1e-9;

std::string deg(double radians) { return fixed(radians * 180.0 / M_PI, 3) + " degrees"; }

std::string pairText(const std::pair<std::string, std::string>& p) {
  return p.first + " / " + p.second;
}

std::string opLabel(int index, const PlanOp& op) {
  std::string label = "op " + std::to_string(index) + " (" + toString(op.kind);
  if (!op.purpose.empty()) label += ", " + op.purpose;
  return label + ")";
}

/// "" when the poses agree within the tolerances, otherwise how far apart they are.
std::string poseMismatch(const Pose& a, const Pose& b, const ValidationOptions& options) {
  const double dp = (a.translation() - b.translation()).norm();
  const double da = rotationDistance(a, b);
  if (dp <= options.position_tolerance && da <= options.angle_tolerance) return "";
  return millimetres(dp, 2) + " and " + deg(da) + " apart (tolerance " +
         millimetres(options.position_tolerance, 2) + ", " + deg(options.angle_tolerance) + ")";
}

bool sameInTool(const Pose& a, const Pose& b) {
  return (a.translation() - b.translation()).norm() <= kInToolMatch &&
         rotationDistance(a, b) <= kInToolMatch;
}

bool finiteVector(const Eigen::VectorXd& q) { return q.allFinite(); }

class Validator {
 public:
  // The model is shared; what the re-simulation moves, it moves in its own copy of the
  // model's world, so the check stays independent of the planner that made the plan.
  Validator(const WorkcellPtr& model, const Scene& world, const Task& task, const Plan& plan,
            const ValidationOptions& options)
      : model_(model),
        scene_(world),
        task_(task),
        plan_(plan),
        options_(options),
        sim_(world),
        world_(model->in(model->stateOf(world), model->collision())) {
    const Scene& scene = scene_;
    const ArmModel& arm = world_.arm();
    q_ = sceneConfiguration(scene, arm);
    opening_ = world_.gripper().clampOpening(scene.state.gripper_opening);
    velocity_ = velocityLimits(arm);
    const std::vector<std::string> names = world_.bodyNames();
    modelled_.insert(modelled_.end(), names.begin(), names.end());
    if (scene.held()) {
      held_ = HeldPart{*scene.held(), scene.heldInTool()};
      // The scene holds it closed: moves may carry it, and an open must come before an unfix.
      gripping_ = true;
    }
    sim_.setToolPose(arm.toolPose(q_));
    report_.min_clearance = options.clearance_limit;
    report_.watched_clearance = options.clearance_limit;
    for (const std::string& name : options.watched_bodies) {
      if (std::find(modelled_.begin(), modelled_.end(), name) != modelled_.end()) {
        watched_.push_back(name);
      }
    }
    for (const std::string& name : modelled_) {
      if (std::find(watched_.begin(), watched_.end(), name) == watched_.end()) {
        unwatched_.push_back(name);
      }
    }
    unwatched_.push_back(kSensedBodyName);
  }

  Validator(const Validator&) = delete;
  Validator& operator=(const Validator&) = delete;

  ValidationReport run() {
    const auto t0 = std::chrono::steady_clock::now();
    if (plan_.status != Plan::Status::Ok) {
      std::string text = "the plan's status is " + std::string(toString(plan_.status));
      if (!plan_.failed_stage.empty()) text += " (stage " + plan_.failed_stage + ")";
      if (!plan_.failure_reason.empty()) text += ": " + plan_.failure_reason;
      general(text + "; only an ok plan can be executed");
    }
    const std::string fingerprint = sceneFingerprint(scene_);
    if (options_.check_fingerprint && Digest::isLegacyDigest(plan_.scene_fingerprint)) {
      general("stale: the plan was made by an earlier version (its scene fingerprint, " +
              plan_.scene_fingerprint +
              ", is a 64-bit digest that does not cover the scene's files); plan it again");
    } else if (options_.check_fingerprint && plan_.scene_fingerprint != fingerprint) {
      general("stale: the plan was made in another world (scene fingerprint " +
              shortDigest(plan_.scene_fingerprint) + ", this scene " + shortDigest(fingerprint) +
              ")");
    }
    if (options_.check_fingerprint && !plan_.task_fingerprint.empty() &&
        plan_.task_fingerprint != taskFingerprint(task_)) {
      general(
          "stale: the plan was made for another task, or the task was edited since (task "
          "fingerprint " +
          shortDigest(plan_.task_fingerprint) + ", this task " +
          shortDigest(taskFingerprint(task_)) + ")");
    }
    if (plan_.ops.empty()) general("the plan has no operations");

    const int step_count = static_cast<int>(task_.steps.size());
    for (size_t i = 0; i < plan_.ops.size(); ++i) {
      const int index = static_cast<int>(i);
      const PlanOp& op = plan_.ops[i];
      if (options_.stop.stopNow()) {
        const StageStatus stopped = options_.stop.status();
        const std::string text =
            std::string(stopped == StageStatus::Cancelled ? "cancelled" : "the deadline passed") +
            " before operation " + std::to_string(i) + " of " + std::to_string(plan_.ops.size()) +
            ": the check is unfinished";
        general(text);
        report_.ok = false;
        report_.stage.finish(stopped, text);
        report_.stage.timing.total_ms = msSince(t0);
        return report_;
      }
      if (op.task_step != step_) {
        if (op.task_step < step_) {
          problem(index, op,
                  "belongs to task step " + std::to_string(op.task_step) +
                      " after operations of step " + std::to_string(step_) +
                      ": steps must come in order");
        } else if (op.task_step >= step_count) {
          problem(index, op,
                  "belongs to task step " + std::to_string(op.task_step) + " but the task has " +
                      std::to_string(step_count) + " step(s)");
        } else {
          finishStep();
          for (int skipped = step_ + 1; skipped < op.task_step; ++skipped) {
            general("task step " + std::to_string(skipped) + " has no operations");
          }
          startStep(op.task_step);
        }
      }
      switch (op.kind) {
        case PlanOp::Kind::Move:
          checkMove(index, op);
          break;
        case PlanOp::Kind::Open:
        case PlanOp::Kind::Close:
          checkGripper(index, op);
          break;
        case PlanOp::Kind::Affix:
          checkAffix(index, op);
          break;
        case PlanOp::Kind::Unfix:
          checkUnfix(index, op);
          break;
        case PlanOp::Kind::Sense:
          checkSense(index, op);
          break;
      }
    }
    finishStep();
    for (int skipped = step_ + 1; skipped < step_count; ++skipped) {
      general("task step " + std::to_string(skipped) + " has no operations");
    }
    if (held_) general("the plan ends with '" + held_->name + "' still held");
    report_.ok = report_.problems.empty();
    if (report_.ok)
      report_.stage.finish(StageStatus::Ok);
    else
      report_.stage.finish(StageStatus::NoSolution, report_.problems.front());
    report_.stage.timing.total_ms = msSince(t0);
    return report_;
  }

 private:
  static std::string shortDigest(const std::string& digest) {
    return digest.empty() ? "(none)" : digest.substr(0, 12);
  }

  void general(const std::string& text) { report_.problems.push_back(text); }
  void problem(int index, const PlanOp& op, const std::string& text) {
    report_.problems.push_back(opLabel(index, op) + ": " + text);
  }

  const ArmModel& arm() const { return world_.arm(); }

  /// "" when `pose` puts the part's solid where `target` does (through one of its symmetries),
  /// otherwise how far the nearest of them is.
  std::string mismatchUpToSymmetry(const std::string& part, const Pose& pose, const Pose& target) {
    auto it = symmetries_.find(part);
    const Body* body = sim_.findBody(part);
    if (it == symmetries_.end()) {
      // The exact symmetries, then those within the tolerance (marked near).
      std::vector<std::pair<Pose, bool>> s{{Pose::Identity(), false}};
      if (body != nullptr && body->geometry) {
        const std::vector<Pose> exact = symmetryTransforms(*body->geometry);
        s.clear();
        for (const Pose& t : exact) s.emplace_back(t, false);
        const double diagonal = body->geometry->bounds().diagonal().norm();
        if (options_.symmetry_tolerance > 0.0 && diagonal > 0.0) {
          for (const Pose& t :
               symmetryTransforms(*body->geometry, options_.symmetry_tolerance / diagonal)) {
            const bool known = std::any_of(exact.begin(), exact.end(), [&](const Pose& e) {
              return (e.linear() - t.linear()).norm() < 1e-6 &&
                     (e.translation() - t.translation()).norm() < 1e-6;
            });
            if (!known) s.emplace_back(t, true);
          }
        }
      }
      it = symmetries_.emplace(part, std::move(s)).first;
    }
    last_near_symmetry_.clear();
    std::string nearest;
    double best = std::numeric_limits<double>::infinity();
    for (const auto& [t, near] : it->second) {
      const Pose equivalent = target * t;
      const std::string m = poseMismatch(pose, equivalent, options_);
      if (m.empty()) {
        if (near) {
          last_near_symmetry_ =
              "'" + part + "' is there through a near-symmetry of the part (its surface within " +
              millimetres(surfaceDeviation(*body->geometry, t,
                                           std::min(0.001, options_.symmetry_tolerance / 3.0)),
                          2) +
              " of itself)";
        }
        return "";
      }
      const double d = (pose.translation() - equivalent.translation()).norm() +
                       0.01 * rotationDistance(pose, equivalent);
      if (d < best) best = d, nearest = m;
    }
    // A part symmetric only within the tolerance (a chamfer 2 mm larger on a hidden side,
    // which the corner test above calls no symmetry): the motion between the two poses is
    // one of its near-symmetries when it moves the surface no farther than the tolerance.
    if (options_.symmetry_tolerance > 0.0 && body != nullptr && body->geometry) {
      const double deviation = surfaceDeviation(*body->geometry, target.inverse() * pose,
                                                std::min(0.001, options_.symmetry_tolerance / 3.0));
      if (deviation <= options_.symmetry_tolerance) {
        last_near_symmetry_ = "'" + part + "' is " + nearest +
                              " from it, but its surface lies within " + millimetres(deviation, 2) +
                              " of it there (a near-symmetry of the part)";
        return "";
      }
    }
    return nearest;
  }

  // ---- task steps ----------------------------------------------------------------------

  void startStep(int step) {
    step_ = step;
    step_open_ = true;
    // What the step was planned against: the boxes of its sense, as the plan records them (or
    // the plan's own, for a portion of a task).
    const PlannedStep* planned = nullptr;
    for (const PlannedStep& s : plan_.task_steps) {
      if (s.index == step) planned = &s;
    }
    const SensedOccupancy* sensed = planned != nullptr && planned->sensed ? &*planned->sensed
                                    : plan_.sensed                        ? &*plan_.sensed
                                                                          : nullptr;
    if (sensed != nullptr) {
      try {
        world_.setSensed(*sensed);
        sensed_changed_ = true;
      } catch (const InputError& e) {
        general("task step " + std::to_string(step) +
                ": its sensed occupancy is malformed: " + e.what());
      }
    }
    const SolveReport solved = solveStep(sim_, task_, step);
    if (solved.status == SolveReport::Status::Inconsistent) {
      general("task step " + std::to_string(step) + ": the relations are inconsistent (" +
              solved.conflict_reason + "): no final pose to check against");
      goal_.reset();
    } else {
      goal_ = solved.pose_world;
    }
  }

  void finishStep() {
    if (!step_open_) return;
    step_open_ = false;
    if (!goal_) return;
    const std::string& part = task_.steps[static_cast<size_t>(step_)].place;
    const Body* body = sim_.findBody(part);
    if (body == nullptr) return;  // solveStep has already refused it
    // Any pose that puts the same solid there is the goal (the part's symmetries).
    const std::string mismatch = mismatchUpToSymmetry(part, body->pose, *goal_);
    if (mismatch.empty() && !last_near_symmetry_.empty()) {
      const std::string text = "task step " + std::to_string(step_) +
                               ": at its final pose from the relations, " + last_near_symmetry_;
      report_.notes.push_back(text);
      report_.near_symmetries.push_back(text);
    }
    if (!mismatch.empty()) {
      general("task step " + std::to_string(step_) + ": '" + part +
              "' does not end at its final pose from the relations: " + mismatch);
    }
  }

  // ---- operations ----------------------------------------------------------------------

  /// A sense op tells where the part was found: the plan that follows is made for it being
  /// there, so the simulated world puts it there (how well the localizer did is the
  /// execution's concern, not the plan's consistency).
  void checkSense(int index, const PlanOp& op) {
    const Body* body = partName(index, op);
    if (body == nullptr) return;
    if (!isFinite(op.pose)) {
      problem(index, op, "the located pose is not finite");
      return;
    }
    if (held_ && held_->name == op.part) {
      problem(index, op, "locates '" + op.part + "' while it is held");
      return;
    }
    if (options_.held_from_world) return;  // the part stays where it really is
    sim_.setPose(op.part, op.pose);
    world_.setBodyPose(op.part, op.pose);
  }

  /// The body an operation names, which must be a part of the scene.
  const Body* partName(int index, const PlanOp& op) {
    if (op.part.empty()) {
      problem(index, op, "names no part");
      return nullptr;
    }
    const Body* body = sim_.findBody(op.part);
    if (body == nullptr) {
      problem(index, op, "'" + op.part + "' is not a body of the scene");
      return nullptr;
    }
    if (body->role != BodyRole::Part) {
      problem(index, op, "'" + op.part + "' is " + toString(body->role) + ", not a part");
      return nullptr;
    }
    return body;
  }

  void checkGripper(int index, const PlanOp& op) {
    const Gripper& gripper = world_.gripper();
    if (!std::isfinite(op.opening) || op.opening < gripper.openingMin() - kRangeSlack ||
        op.opening > gripper.openingMax() + kRangeSlack) {
      problem(index, op,
              "opening " + millimetres(op.opening, 2) + " is outside the gripper's range [" +
                  millimetres(gripper.openingMin(), 2) + ", " +
                  millimetres(gripper.openingMax(), 2) + "]");
      return;
    }
    if (op.kind == PlanOp::Kind::Close) opening_before_close_ = opening_;
    opening_ = gripper.clampOpening(op.opening);
    gripping_ = op.kind == PlanOp::Kind::Close;
  }

  void checkAffix(int index, const PlanOp& op) {
    const Body* body = partName(index, op);
    if (body == nullptr) return;
    if (held_) {
      problem(index, op, "the gripper already holds '" + held_->name + "'");
      return;
    }
    if (index == 0 || plan_.ops[static_cast<size_t>(index - 1)].kind != PlanOp::Kind::Close) {
      problem(index, op,
              "does not come right after a close: the gripper is not closed on '" + op.part + "'");
    }
    const Pose tool = arm().toolPose(q_);
    if (options_.held_from_world) {
      // Against the truth the part is where it really is: the closing jaws slide it to their
      // middle, and what the localizer missed is a note, not a fault of the plan.
      const Pose believed = tool * op.held_in_tool;
      const double dp = (believed.translation() - body->pose.translation()).norm();
      const double da = rotationDistance(believed, body->pose);
      centreBetweenJaws(op.part, tool);
      if (dp > 1e-4 || da > 1e-3) {
        const std::string after = mismatchUpToSymmetry(op.part, believed, body->pose);
        report_.notes.push_back(
            opLabel(index, op) + ": '" + op.part + "' lay " + millimetres(dp, 2) + " and " +
            deg(da) + " from where the plan located it; " +
            (after.empty() && !last_near_symmetry_.empty()
                 ? "held where the plan believes it up to a near-symmetry: " + last_near_symmetry_
             : after.empty() ? std::string("the closing jaws took it where the plan holds it")
                             : "held " + after + " from where the plan believes it"));
      }
    } else {
      const std::string mismatch = poseMismatch(tool * op.held_in_tool, body->pose, options_);
      if (!mismatch.empty()) {
        problem(index, op,
                "held_in_tool does not put '" + op.part +
                    "' where it is: the tool's pose times held_in_tool and the part are " +
                    mismatch);
      }
    }
    checkFingersHold(index, op);
    const Pose in_tool = options_.held_from_world ? tool.inverse() * body->pose : op.held_in_tool;
    held_ = HeldPart{op.part, in_tool};
    sim_.affixAt(op.part, in_tool);
    sim_.setToolPose(tool);
  }

  /// What closing parallel jaws do to a part a little off where they expect it: the part rests
  /// on its support, so it can turn only about the vertical; its upright face nearest to facing
  /// the jaws is turned square to them (within 10 degrees) about the vertical through the grip
  /// point,
  /// whether the jaws come from above or from the side (the closing axis horizontal); then the
  /// part is slid along the closing axis to their middle (when it lies within the jaws' open
  /// span): its extent along that axis within the fingers' slab, from its triangles clipped to
  /// the slab.
  void centreBetweenJaws(const std::string& part, const Pose& tool) {
    const Body* body = sim_.findBody(part);
    if (body == nullptr || !body->geometry) return;
    const Gripper& gripper = world_.gripper();
    const Pose g = tool * gripper.mountPose();
    const Eigen::Vector3d closing = g.linear().col(1);
    if (std::abs(closing.z()) < 0.2) {
      const Eigen::Vector2d across = closing.head<2>().normalized();
      double best = std::cos(10.0 * M_PI / 180.0), area = 0.0;
      double turn = 0.0;
      for (const Face& f : body->geometry->faces()) {
        const Eigen::Vector3d n = body->pose.linear() * f.normal;
        if (std::abs(n.z()) > 0.2) continue;
        Eigen::Vector2d h = n.head<2>().normalized();
        const double c = h.dot(across);
        if (std::abs(c) < best || f.area <= area) continue;
        if (c < 0) h = -h;
        area = f.area;
        turn = std::atan2(h.x() * across.y() - h.y() * across.x(), h.dot(across));
      }
      if (area > 0.0 && std::abs(turn) > 1e-9) {
        Pose r = Pose::Identity();
        r.linear() = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        Pose about = Pose::Identity();
        about.translation() = (g * gripper.gripPoint()).translation();
        const Pose turned = about * r * about.inverse() * body->pose;
        sim_.setPose(part, turned);
        world_.setBodyPose(part, turned);
      }
    }
    const Pose to_g = g.inverse() * sim_.body(part).pose;
    const GripperSpec& spec = gripper.spec();
    const double tip = gripper.fingerTipZ();
    const double top = tip - spec.finger.z();
    const double half_x = 0.5 * spec.finger.x();
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    const Polyhedron& poly = *body->geometry;
    for (const Eigen::Vector3i& t : poly.triangles()) {
      std::vector<Eigen::Vector3d> polygon = {
          to_g * poly.vertices()[t[0]], to_g * poly.vertices()[t[1]], to_g * poly.vertices()[t[2]]};
      // Clipped by the slab's four planes: x within the finger's width, z along the finger.
      const auto clip = [&](int axis, double bound, double sign) {
        std::vector<Eigen::Vector3d> out;
        for (size_t k = 0; k < polygon.size(); ++k) {
          const Eigen::Vector3d& a = polygon[k];
          const Eigen::Vector3d& b = polygon[(k + 1) % polygon.size()];
          const double da = sign * (bound - a[axis]), db = sign * (bound - b[axis]);
          if (da >= 0) out.push_back(a);
          if ((da >= 0) != (db >= 0)) out.push_back(a + (b - a) * (da / (da - db)));
        }
        polygon.swap(out);
      };
      clip(0, half_x, 1.0);
      clip(0, -half_x, -1.0);
      clip(2, tip, 1.0);
      clip(2, top, -1.0);
      for (const Eigen::Vector3d& v : polygon) {
        lo = std::min(lo, v.y());
        hi = std::max(hi, v.y());
      }
    }
    if (!(hi >= lo)) return;
    const double shift = -0.5 * (lo + hi);
    // Beyond the clearance the open fingers leave on either side, a finger lands on the part.
    const double reach = 0.5 * (opening_before_close_ - (hi - lo));
    if (std::abs(shift) < 1e-9 || std::abs(shift) > std::max(reach, 0.0)) return;
    Pose moved = sim_.body(part).pose;
    moved.translation() += shift * g.linear().col(1);
    sim_.setPose(part, moved);
    world_.setBodyPose(part, moved);
  }

  /// The fingers are closed on the part: free of it a little wider, both in it a little narrower.
  void checkFingersHold(int index, const PlanOp& op) {
    const auto touching = [&](double opening, bool& left, bool& right) {
      CollisionQuery query;
      query.all_pairs = true;
      const CollisionReport r = world_.check(q_, opening, std::nullopt, query);
      left = right = false;
      for (const auto& [a, b] : r.pairs) {
        const std::string& other = a == op.part ? b : (b == op.part ? a : std::string());
        if (other == Gripper::kBoxNames[Gripper::kFingerLeft]) left = true;
        if (other == Gripper::kBoxNames[Gripper::kFingerRight]) right = true;
      }
    };
    bool left = false, right = false;
    touching(opening_ + kGripProbe, left, right);
    if (left || right) {
      problem(index, op,
              std::string("the ") +
                  (left && right ? "fingers still touch"
                   : left        ? "left finger still touches"
                                 : "right finger still touches") +
                  " '" + op.part + "' " + millimetres(kGripProbe, 2) + " wider than the opening " +
                  millimetres(opening_, 2) + ": the gripper is closed into the part, not on it");
    }
    touching(opening_ - kGripProbe, left, right);
    if (!left || !right) {
      const std::string which = !left && !right ? "neither finger touches"
                                : !left         ? "the left finger does not touch"
                                                : "the right finger does not touch";
      problem(index, op,
              "the gripper is not closed on '" + op.part + "': " + which + " it " +
                  millimetres(kGripProbe, 2) + " narrower than the opening " +
                  millimetres(opening_, 2));
    }
  }

  void checkUnfix(int index, const PlanOp& op) {
    const Body* body = partName(index, op);
    if (body == nullptr) return;
    if (!held_ || held_->name != op.part) {
      problem(index, op,
              "'" + op.part + "' is not held" +
                  (held_ ? " (the gripper holds '" + held_->name + "')" : ""));
      return;
    }
    if (gripping_) {
      problem(index, op, "the gripper has not opened since it closed on '" + op.part + "'");
    }
    const Pose where = arm().toolPose(q_) * held_->in_tool;
    const std::string mismatch =
        options_.held_from_world ? std::string() : poseMismatch(op.pose, where, options_);
    if (!mismatch.empty()) {
      problem(
          index, op,
          "the pose it leaves '" + op.part + "' at and where the gripper holds it are " + mismatch);
    }
    sim_.unfix(op.part);
    if (options_.held_from_world) {
      sim_.setPose(op.part, where);
      world_.setBodyPose(op.part, where);
    } else if (isFinite(op.pose)) {
      sim_.setPose(op.part, op.pose);
      world_.setBodyPose(op.part, op.pose);
    } else {
      world_.setBodyPose(op.part, where);
    }
    held_.reset();
  }

  void checkMove(int index, const PlanOp& op) {
    ++report_.moves_checked;
    const ArmModel& arm = this->arm();
    const int dof = arm.dof();
    if (op.path.size() < 2) {
      problem(index, op,
              "has " + std::to_string(op.path.size()) + " waypoint(s); a move needs at least 2");
      if (op.path.size() == 1 && op.path[0].size() == dof && finiteVector(op.path[0])) {
        moveTo(op.path[0]);
      }
      return;
    }
    for (size_t k = 0; k < op.path.size(); ++k) {
      if (op.path[k].size() != dof || !finiteVector(op.path[k])) {
        problem(index, op,
                "waypoint " + std::to_string(k) + " does not have " + std::to_string(dof) +
                    " finite joint values");
        return;
      }
    }
    checkLimits(index, op);
    const double jump = (op.path.front() - q_).cwiseAbs().maxCoeff();
    if (jump > kJointMatch) {
      Eigen::Index joint = 0;
      (op.path.front() - q_).cwiseAbs().maxCoeff(&joint);
      problem(index, op,
              "does not start where the arm is: joint " + std::to_string(joint + 1) + " is " +
                  fixed(jump, 6) + " rad away");
    }
    if (std::abs(op.opening - opening_) > kOpeningMatch) {
      problem(index, op,
              "says the gripper is at " + millimetres(op.opening, 2) + " but it is at " +
                  millimetres(opening_, 2));
    }
    if (op.part.empty() && held_) {
      problem(index, op, "does not name the part it carries, '" + held_->name + "'");
    } else if (!op.part.empty() && !held_) {
      problem(index, op, "says it carries '" + op.part + "' but no part is held");
    } else if (held_ && op.part != held_->name) {
      problem(index, op,
              "says it carries '" + op.part + "' but the gripper holds '" + held_->name + "'");
    } else if (held_ && !options_.held_from_world && !sameInTool(op.held_in_tool, held_->in_tool)) {
      problem(index, op,
              "carries '" + op.part + "' at another pose in the tool than it was affixed at (" +
                  millimetres((op.held_in_tool.translation() - held_->in_tool.translation()).norm(),
                              2) +
                  ", " + deg(rotationDistance(op.held_in_tool, held_->in_tool)) + ")");
    }
    if (held_ && !gripping_) {
      problem(index, op, "carries '" + held_->name + "' with the gripper open");
    }
    checkTimes(index, op);
    checkCollisions(index, op);
    moveTo(op.path.back());
  }

  void moveTo(const Eigen::VectorXd& q) {
    q_ = q;
    sim_.setToolPose(arm().toolPose(q_));
  }

  void checkLimits(int index, const PlanOp& op) {
    const ArmModel& arm = this->arm();
    int outside = 0;
    std::string first;
    for (size_t k = 0; k < op.path.size(); ++k) {
      if (arm.withinLimits(op.path[k], 1e-9)) continue;
      if (outside++ > 0) continue;
      for (int j = 0; j < arm.dof(); ++j) {
        const Joint& joint = arm.joints()[static_cast<size_t>(j)];
        const double v = op.path[k][j];
        if (v < joint.lower - 1e-9 || v > joint.upper + 1e-9) {
          first = "waypoint " + std::to_string(k) + " is outside the joint limits: joint " +
                  std::to_string(j + 1) + " (" + joint.name + ") = " + fixed(v, 4) +
                  " rad, limits [" + fixed(joint.lower, 4) + ", " + fixed(joint.upper, 4) + "]";
          break;
        }
      }
    }
    if (outside == 0) return;
    if (outside > 1) first += " (and " + std::to_string(outside - 1) + " more waypoint(s))";
    problem(index, op, first);
  }

  void checkTimes(int index, const PlanOp& op) {
    if (op.times.size() != op.path.size()) {
      problem(index, op,
              "has " + std::to_string(op.times.size()) + " time(s) for " +
                  std::to_string(op.path.size()) + " waypoints");
      return;
    }
    for (size_t k = 0; k < op.times.size(); ++k) {
      if (!std::isfinite(op.times[k])) {
        problem(index, op, "time " + std::to_string(k) + " is not finite");
        return;
      }
    }
    for (size_t k = 0; k + 1 < op.times.size(); ++k) {
      if (op.times[k + 1] < op.times[k]) {
        problem(index, op,
                "times decrease at waypoint " + std::to_string(k + 1) + " (" +
                    fixed(op.times[k], 4) + " s, then " + fixed(op.times[k + 1], 4) + " s)");
        return;
      }
    }
    for (size_t k = 0; k + 1 < op.path.size(); ++k) {
      const double dt = op.times[k + 1] - op.times[k];
      for (int j = 0; j < arm().dof(); ++j) {
        const double dq = std::abs(op.path[k + 1][j] - op.path[k][j]);
        const double limit = velocity_[j];
        if (dq <= limit * dt * (1.0 + 1e-6) + 1e-9) continue;
        problem(index, op,
                "segment " + std::to_string(k) + " is too fast: joint " + std::to_string(j + 1) +
                    " moves " + fixed(dq, 4) + " rad in " + fixed(dt, 4) + " s (limit " +
                    fixed(limit, 3) + " rad/s)");
        return;
      }
    }
  }

  bool isContact(const std::pair<std::string, std::string>& pair,
                 const std::vector<std::string>& contacts) const {
    if (!held_) return false;
    const std::string* other = pair.first == held_->name    ? &pair.second
                               : pair.second == held_->name ? &pair.first
                                                            : nullptr;
    return other != nullptr &&
           std::find(contacts.begin(), contacts.end(), *other) != contacts.end();
  }

  void checkCollisions(int index, const PlanOp& op) {
    // Contacts the plan lists that the collision world knows (others are a problem).
    std::vector<std::string> contacts;
    for (const std::string& c : op.contacts) {
      if (std::find(modelled_.begin(), modelled_.end(), c) == modelled_.end()) {
        problem(index, op, "lists contact '" + c + "', which is not a modelled body");
      } else if (held_) {
        contacts.push_back(c);
      }
    }
    const size_t n = op.path.size();
    std::vector<double> along(n, 0.0);  // cumulative bound on any point's travel (m)
    for (size_t k = 0; k + 1 < n; ++k) {
      along[k + 1] = along[k] + world_.displacementBound(op.path[k], op.path[k + 1], held_);
    }
    const double total = along.back();
    // The contact rule's window: the end of the move its contacts are at.
    const auto in_window = [&](double s) {
      const bool first = s <= kContactReach + 1e-12;
      const bool last = s >= total - kContactReach - 1e-12;
      switch (op.contact_end) {
        case PlanOp::ContactEnd::First:
          return first;
        case PlanOp::ContactEnd::Last:
          return last;
        case PlanOp::ContactEnd::None:
          return false;
        case PlanOp::ContactEnd::Either:
          break;
      }
      return first || last;
    };

    SegmentQuery segment_query;
    segment_query.resolution = options_.resolution;
    segment_query.earliest = true;
    int colliding = 0;
    std::string first;
    for (size_t k = 0; k + 1 < n; ++k) {
      ++report_.segments_checked;
      std::string hit;
      if (contacts.empty()) {
        const SegmentReport r =
            world_.checkSegment(op.path[k], op.path[k + 1], opening_, held_, segment_query);
        if (r.collision) {
          hit = (r.report.pairs.empty() ? std::string("?") : pairText(r.report.pairs.front())) +
                sensedDepth(r.report.pairs, r.q) + " at t = " + fixed(r.t, 2);
          watchHits(r.report.pairs);
        }
      } else {
        hit = sampleWithContacts(op.path[k], op.path[k + 1], along[k], along[k + 1] - along[k],
                                 contacts, in_window);
      }
      if (hit.empty()) continue;
      if (colliding++ == 0) first = "segment " + std::to_string(k) + " collides: " + hit;
    }
    if (colliding > 0) {
      if (colliding > 1) first += " (and " + std::to_string(colliding - 1) + " more segment(s))";
      problem(index, op, first);
    }

    CollisionQuery clearance_query;
    clearance_query.want_clearance = true;
    clearance_query.clearance_limit = options_.clearance_limit;
    for (size_t k = 0; k < n; ++k) {
      CollisionQuery query = clearance_query;
      query.ignore_bodies = contacts;  // touching them is what the move is for
      const CollisionReport r = world_.check(op.path[k], opening_, held_, query);
      report_.min_clearance = std::min(report_.min_clearance, r.clearance);
    }
    if (!watched_.empty()) watchClearance(op);
  }

  /// " (box 12, 4.1 mm deep)" when a pair is a moving object in the sensed occupancy.
  std::string sensedDepth(const std::vector<std::pair<std::string, std::string>>& pairs,
                          const Eigen::VectorXd& q) const {
    const bool sensed = std::any_of(pairs.begin(), pairs.end(), [](const auto& p) {
      return p.first == kSensedBodyName || p.second == kSensedBodyName;
    });
    if (!sensed || q.size() != arm().dof()) return "";
    const std::optional<SensedContact> c = world_.sensedContact(q, opening_, held_);
    if (!c) return "";
    return " (" + c->object + " in sensed box " + std::to_string(c->box) + ", " +
           (c->depth > 0.0 ? millimetres(c->depth, 2) + " deep" : "surfaces crossing") + ")";
  }

  void watchHits(const std::vector<std::pair<std::string, std::string>>& pairs) {
    for (const auto& p : pairs) {
      for (const std::string& w : watched_) {
        if (p.first == w || p.second == w) report_.watched_hits.push_back(pairText(p));
      }
    }
  }

  /// Clearance to the watched bodies alone, along the whole move.
  void watchClearance(const PlanOp& op) {
    CollisionQuery query;
    query.self = false;
    query.want_clearance = true;
    query.clearance_limit = options_.clearance_limit;
    query.ignore_bodies = unwatched_;
    const auto at = [&](const Eigen::VectorXd& q) {
      const CollisionReport r = world_.check(q, opening_, held_, query);
      if (r.collision) {
        for (const auto& p : r.pairs) report_.watched_hits.push_back(pairText(p));
      }
      if (r.clearance < report_.watched_clearance) {
        report_.watched_clearance = r.clearance;
        report_.watched_pair = r.closest_pair;
      }
    };
    for (size_t k = 0; k + 1 < op.path.size(); ++k) {
      const double bound = world_.displacementBound(op.path[k], op.path[k + 1], held_);
      const int steps =
          std::max(1, static_cast<int>(std::ceil(bound / options_.watched_resolution)));
      for (int i = 0; i < steps; ++i) {
        at(op.path[k] + (static_cast<double>(i) / steps) * (op.path[k + 1] - op.path[k]));
      }
    }
    at(op.path.back());
  }

  /// A segment of a move with listed contacts: every sample at the resolution, by the contact
  /// rule (core/task/contact_rule.hpp): the held part may touch a contact anywhere, overlap it
  /// within the window. Returns "" when acceptable, else the first offending pair and t.
  template <typename Window>
  std::string sampleWithContacts(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double s0,
                                 double length, const std::vector<std::string>& contacts,
                                 const Window& in_window) {
    const int steps = std::max(1, static_cast<int>(std::ceil(length / options_.resolution)));
    CollisionQuery query;
    query.all_pairs = true;
    for (int i = 0; i <= steps; ++i) {
      const double t = static_cast<double>(i) / steps;
      const Eigen::VectorXd q = a + t * (b - a);
      const CollisionReport r = world_.check(q, opening_, held_, query);
      if (!r.collision) continue;
      const Pose part = held_ ? arm().toolPose(q) * held_->in_tool : Pose::Identity();
      const auto violations =
          contactViolations(r, sim_, held_ ? &*held_ : nullptr, part, contacts,
                            options_.contact_tolerance, in_window(s0 + t * length));
      if (violations.empty()) continue;
      watchHits(violations);
      const auto& pair = violations.front();
      std::string depth;
      if (isContact(pair, contacts)) {
        const std::string& other = pair.first == held_->name ? pair.second : pair.first;
        depth = " (" + millimetres(contactDepth(sim_, held_->name, part, other), 2) +
                " deep, a touch is at most " + millimetres(options_.contact_tolerance, 2) + ")";
      }
      return pairText(pair) + depth + sensedDepth({pair}, q) + " at t = " + fixed(t, 2);
    }
    return "";
  }

  WorkcellPtr model_;
  const Scene& scene_;
  const Task& task_;
  const Plan& plan_;
  const ValidationOptions& options_;
  Scene sim_;  ///< the world as the operations so far leave it
  CollisionWorld world_;
  std::vector<std::string> modelled_;
  std::vector<std::string> watched_, unwatched_;
  std::map<std::string, std::vector<std::pair<Pose, bool>>> symmetries_;  // (motion, near)
  std::string last_near_symmetry_;  // what the last mismatchUpToSymmetry() accepted as one
  bool sensed_changed_ = false;
  double opening_before_close_ = 0.0;
  Eigen::VectorXd q_;
  Eigen::VectorXd velocity_;
  double opening_ = 0.0;
  std::optional<HeldPart> held_;
  bool gripping_ = false;  ///< the last gripper operation was a close
  int step_ = -1;
  bool step_open_ = false;
  std::optional<Pose> goal_;
  ValidationReport report_;
};

}  // namespace

ValidationReport validatePlan(const Scene& scene, const Task& task, const Plan& plan,
                              const ValidationOptions& options) {
  return validatePlan(Workcell::build(scene), scene, task, plan, options);
}

ValidationReport validatePlan(const WorkcellPtr& model, const Task& task, const Plan& plan,
                              const ValidationOptions& options) {
  HANDEY_REQUIRE(model != nullptr, "no workcell model to check in");
  return validatePlan(model, model->scene(), task, plan, options);
}

ValidationReport validatePlan(const WorkcellPtr& model, const Scene& world, const Task& task,
                              const Plan& plan, const ValidationOptions& options) {
  Validator validator(Workcell::forScene(world, model), world, task, plan, options);
  return validator.run();
}

}  // namespace handey
