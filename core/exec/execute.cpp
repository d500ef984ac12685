#include "core/exec/execute.hpp"

#include <algorithm>

#include "core/common/digest.hpp"
#include "core/common/error.hpp"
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
  if (sceneFingerprint(world) != plan.scene_fingerprint) {
    return "stale: the world changed since the plan was made";
  }
  return "";
}

}  // namespace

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
