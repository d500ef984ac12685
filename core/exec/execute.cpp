#include "core/exec/execute.hpp"

#include <algorithm>
#include <cmath>

#include "core/common/digest.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {
namespace {

std::string opLabel(int index, const PlanOp& op) {
  std::string label = "op " + std::to_string(index) + " (" + toString(op.kind);
  if (!op.purpose.empty()) label += ", " + op.purpose;
  return label + ")";
}

/// Why the plan may not run in this world, or "".
std::string refusal(const Plan& plan, const Approval& approval, const Scene& world) {
  const std::string digest = planDigest(plan);
  if (approval.plan_digest.empty()) return "not approved: the operator has not approved this plan";
  if (Digest::isLegacyDigest(approval.plan_digest)) return legacyApprovalText();
  if (approval.plan_digest != digest) {
    return "approved for another plan: the approval is bound to plan " +
           approval.plan_digest.substr(0, 12) + ", this plan is " + digest.substr(0, 12);
  }
  if (plan.status != Plan::Status::Ok) {
    std::string text = "the plan failed";
    if (!plan.failed_stage.empty()) text += " at stage " + plan.failed_stage;
    return text + ": there is nothing to execute";
  }
  if (Digest::isLegacyDigest(plan.scene_fingerprint)) return legacyFingerprintText();
  if (!world.state.known) {
    return "the robot's state in the world is unknown (the link was lost during an execution): "
           "read it from the controller again and plan again";
  }
  if (sceneFingerprint(world) != plan.scene_fingerprint) {
    return "stale: the world changed since the plan was made";
  }
  return "";
}

}  // namespace

std::string controllerMismatch(const Scene& world, const ArmModel& arm, const RobotDriver& driver) {
  const Eigen::VectorXd expected = sceneConfiguration(world, arm);
  const Eigen::VectorXd q = driver.currentJoints();
  if (q.size() != expected.size()) {
    return "the controller reports " + std::to_string(q.size()) + " joints, the plan's arm has " +
           std::to_string(expected.size()) + ": nothing was run";
  }
  for (int j = 0; j < q.size(); ++j) {
    const double off = std::abs(q[j] - expected[j]);
    if (!(off <= kStartJointTolerance)) {
      return "the controller's arm is not where the plan starts: joint " + std::to_string(j + 1) +
             " is at " + fixed(q[j], 4) + " rad, the plan starts at " + fixed(expected[j], 4) +
             " (" + fixed(off, 4) + " rad apart, at most " + fixed(kStartJointTolerance, 4) +
             "): nothing was run; read the robot's state and plan again";
    }
  }
  const double open =
      world.state.gripper_opening < 0.0 ? world.gripper.opening_max : world.state.gripper_opening;
  const double opening = driver.currentOpening();
  if (!(std::abs(opening - open) <= kStartOpeningTolerance)) {
    return "the controller's gripper is open " + fixed(1000.0 * opening, 1) +
           " mm, the plan starts with it at " + fixed(1000.0 * open, 1) + " mm (at most " +
           fixed(1000.0 * kStartOpeningTolerance, 1) + " mm apart): nothing was run";
  }
  if (const std::optional<bool> holds = driver.holding()) {
    const bool planned = world.held().has_value();
    if (*holds != planned) {
      return std::string("the controller's gripper ") +
             (*holds ? "holds a part" : "holds nothing") + ", the plan starts with " +
             (planned ? "'" + *world.held() + "' held" : std::string("nothing held")) +
             ": nothing was run (a part left in the hand by an interrupted execution?)";
    }
  }
  return "";
}

Approval approve(const Plan& plan) { return Approval{planDigest(plan)}; }

std::string legacyApprovalText() {
  return "the approval is a 16-digit digest of an earlier version (64-bit FNV-1a, which can be "
         "forged by a second plan with the same digest); approve the plan again: approvals are "
         "now bound by SHA-256 (64 hexadecimal digits)";
}

std::string legacyFingerprintText() {
  return "the plan was made by an earlier version: its scene fingerprint is a 16-digit digest "
         "(64-bit FNV-1a) that does not cover the contents of the scene's files; plan it again";
}

const char* toString(ExecutionReport::Status status) {
  switch (status) {
    case ExecutionReport::Status::Completed:
      return "completed";
    case ExecutionReport::Status::Refused:
      return "refused";
    case ExecutionReport::Status::Failed:
      return "failed";
    case ExecutionReport::Status::Cancelled:
      return "cancelled";
  }
  return "refused";
}

ExecutionReport execute(const Plan& plan, const Approval& approval, Scene& world,
                        RobotDriver& driver, const ExecuteOptions& options) {
  ExecutionReport report;
  report.driver = driver.name();
  report.reason = refusal(plan, approval, world);
  if (report.reason.empty() && !driver.stateKnown()) {
    report.reason = "the robot's state is unknown (" + driver.name() +
                    " lost the link): reconnect, check the world and approve a new plan";
  }
  if (!report.reason.empty()) {
    report.status = ExecutionReport::Status::Refused;
    return report;
  }
  const ArmModelPtr arm = options.arm ? options.arm : loadSceneArm(world, /*load_meshes=*/false);
  // Before anything moves (the sense and the first open included): the controller's arm,
  // gripper and hold are where the plan starts.
  report.reason = controllerMismatch(world, *arm, driver);
  if (!report.reason.empty()) {
    report.status = ExecutionReport::Status::Refused;
    return report;
  }
  const int count = static_cast<int>(plan.ops.size());
  const auto touched = [&](const std::string& part) {
    if (std::find(report.parts_moved.begin(), report.parts_moved.end(), part) ==
        report.parts_moved.end()) {
      report.parts_moved.push_back(part);
    }
  };
  for (int i = 0; i < count; ++i) {
    const PlanOp& op = plan.ops[static_cast<size_t>(i)];
    if (options.cancel != nullptr && options.cancel->load()) {
      report.status = ExecutionReport::Status::Cancelled;
      report.reason =
          "cancelled after " + std::to_string(i) + " of " + std::to_string(count) + " operations";
      return report;
    }
    try {
      switch (op.kind) {
        case PlanOp::Kind::Move: {
          driver.moveJoints(op.path, op.times);
          const Eigen::VectorXd q = driver.currentJoints();
          world.state.q.assign(q.data(), q.data() + q.size());
          world.setToolPose(arm->toolPose(q));
          if (op.times.size() >= 2) report.time_s += op.times.back() - op.times.front();
          break;
        }
        case PlanOp::Kind::Open:
        case PlanOp::Kind::Close:
          driver.setGripper(op.opening);
          world.state.gripper_opening = driver.currentOpening();
          break;
        case PlanOp::Kind::Affix: {
          world.affixAt(op.part, op.held_in_tool);
          // The world model follows the arm: the part is where the tool holds it.
          const Eigen::VectorXd q = driver.currentJoints();
          world.setToolPose(arm->toolPose(q));
          touched(op.part);
          break;
        }
        case PlanOp::Kind::Unfix:
          world.unfix(op.part);
          touched(op.part);
          break;
        case PlanOp::Kind::Sense: {
          const DepthMap map = driver.acquireDepth();
          ++report.depth_maps;
          if (world.held() != op.part) world.setPose(op.part, op.pose);
          break;
        }
      }
    } catch (const DriverError& e) {
      report.status = ExecutionReport::Status::Failed;
      report.reason = opLabel(i, op) + ": " + e.what();
      return report;
    } catch (const InputError& e) {
      report.status = ExecutionReport::Status::Failed;
      report.reason = opLabel(i, op) + ": " + e.what();
      return report;
    }
    report.ops_executed = i + 1;
    if (options.progress) options.progress(i, count, op);
  }
  report.status = ExecutionReport::Status::Completed;
  return report;
}

}  // namespace handey
