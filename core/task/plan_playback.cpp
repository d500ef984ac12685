#include "core/task/plan_playback.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <utility>

#include "core/robot/gripper.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {
namespace {

constexpr double kTimeEpsilon = 1e-9;

double opDuration(const PlanOp& op) {
  return op.kind == PlanOp::Kind::Move && !op.times.empty() ? op.times.back() : 0.0;
}

// The configuration `elapsed` seconds into a move: straight in joint space between the
// waypoints the move reaches at times[k], as the plan was checked.
Eigen::VectorXd interpolate(const PlanOp& move, double elapsed) {
  const auto& path = move.path;
  const auto& times = move.times;
  if (elapsed <= times.front()) return path.front();
  if (elapsed >= times.back()) return path.back();
  const auto next = std::upper_bound(times.begin(), times.end(), elapsed);
  const std::size_t k =
      static_cast<std::size_t>(next - times.begin());  // times[k-1] <= e < times[k]
  const double span = times[k] - times[k - 1];
  const double alpha = span > 0.0 ? (elapsed - times[k - 1]) / span : 1.0;
  return (1.0 - alpha) * path[k - 1] + alpha * path[k];
}

}  // namespace

const char* toString(PlaybackMarker::Kind kind) {
  switch (kind) {
    case PlaybackMarker::Kind::Grasp:
      return "grasp";
    case PlaybackMarker::Kind::RegraspPlacement:
      return "regrasp placement";
    case PlaybackMarker::Kind::Placement:
      return "placement";
  }
  return "?";
}

void PlanPlayback::load(const Plan& plan, const Scene& world, ArmModelPtr arm) {
  loaded_ = true;
  ops_ = plan.ops;
  arm_ = std::move(arm);
  op_start_.clear();
  markers_.clear();
  duration_ = 0.0;
  start_frame_ = PlaybackFrame{};
  start_held_in_tool_ = Pose::Identity();
  // The world before the first operation, as the interpreter starts from it.
  if (arm_) {
    try {
      start_frame_.q = sceneConfiguration(world, *arm_);
    } catch (const std::exception&) {
      start_frame_.q = Eigen::VectorXd::Zero(arm_->dof());
    }
  }
  for (const PlanOp& op : ops_) {
    if (op.kind == PlanOp::Kind::Move && !op.path.empty()) {
      if (start_frame_.q.size() == 0) start_frame_.q = op.path.front();
      break;
    }
  }
  start_frame_.opening = Gripper(world.gripper).clampOpening(world.state.gripper_opening);
  for (const Body& b : world.bodies()) {
    if (b.role == BodyRole::Part) start_frame_.part_poses[b.name] = b.pose;
  }
  if (world.held()) {
    start_frame_.held = *world.held();
    start_frame_.held_pose = world.body(*world.held()).pose;
    start_held_in_tool_ = world.heldInTool();
  }
  double t = 0.0;
  for (const PlanOp& op : ops_) {
    op_start_.push_back(t);
    t += opDuration(op);
  }
  duration_ = t;

  // The last release of each task step puts the part at its goal; earlier ones are regrasps.
  std::map<int, int> last_unfix;
  for (int i = 0; i < static_cast<int>(ops_.size()); ++i) {
    if (ops_[i].kind == PlanOp::Kind::Unfix) last_unfix[ops_[i].task_step] = i;
  }
  for (int i = 0; i < static_cast<int>(ops_.size()); ++i) {
    const PlanOp& op = ops_[i];
    if (op.kind != PlanOp::Kind::Affix && op.kind != PlanOp::Kind::Unfix) continue;
    PlaybackMarker m;
    m.time = op_start_[i];
    m.op = i;
    m.task_step = op.task_step;
    m.part = op.part;
    if (op.kind == PlanOp::Kind::Affix) {
      m.kind = PlaybackMarker::Kind::Grasp;
      const PlaybackFrame f = frameAt(m.time);
      const auto at = f.part_poses.find(op.part);
      if (at != f.part_poses.end()) m.pose = at->second;
      m.label = "grasp " + op.part;
    } else {
      const bool final = last_unfix[op.task_step] == i;
      m.kind = final ? PlaybackMarker::Kind::Placement : PlaybackMarker::Kind::RegraspPlacement;
      m.pose = op.pose;
      m.label = final ? op.part + " placed" : "regrasp placement of " + op.part;
    }
    markers_.push_back(m);
  }
}

void PlanPlayback::unload() {
  loaded_ = false;
  ops_.clear();
  op_start_.clear();
  markers_.clear();
  duration_ = 0.0;
}

PlaybackFrame PlanPlayback::frameAt(double t) const {
  PlaybackFrame f = start_frame_;
  if (!loaded_) return f;
  t = std::clamp(t, 0.0, duration_);
  f.time = t;
  Pose held_in_tool = start_held_in_tool_;
  for (int i = 0; i < static_cast<int>(ops_.size()); ++i) {
    if (op_start_[i] > t + kTimeEpsilon) break;
    const PlanOp& op = ops_[i];
    f.op = i;
    bool in_progress = false;
    switch (op.kind) {
      case PlanOp::Kind::Sense:
        f.part_poses[op.part] = op.pose;
        break;
      case PlanOp::Kind::Move:
        if (!op.path.empty()) {
          const double elapsed = t - op_start_[i];
          in_progress = elapsed < opDuration(op) - kTimeEpsilon;
          f.q = in_progress ? interpolate(op, elapsed) : op.path.back();
        }
        f.opening = op.opening;
        break;
      case PlanOp::Kind::Open:
      case PlanOp::Kind::Close:
        f.opening = op.opening;
        break;
      case PlanOp::Kind::Affix:
        f.held = op.part;
        held_in_tool = op.held_in_tool;
        break;
      case PlanOp::Kind::Unfix:
        f.held.reset();
        f.part_poses[op.part] = op.pose;
        break;
    }
    if (in_progress) break;
  }
  if (arm_ && f.q.size() == arm_->dof()) f.tool = arm_->toolPose(f.q);
  if (f.held) {
    f.held_pose = f.tool * held_in_tool;
    f.part_poses[*f.held] = f.held_pose;
  }
  return f;
}

bool PlanPlayback::seek(double t) {
  if (!std::isfinite(t)) return false;
  frame_ = frameAt(t);
  return true;
}

double PlanPlayback::nextBoundary() const {
  double next = duration_;
  for (std::size_t i = 0; i < op_start_.size(); ++i) {
    for (double b : {op_start_[i], op_start_[i] + opDuration(ops_[i])}) {
      if (b > frame_.time + kTimeEpsilon) next = std::min(next, b);
    }
  }
  return next;
}

double PlanPlayback::previousBoundary() const {
  double previous = 0.0;
  for (std::size_t i = 0; i < op_start_.size(); ++i) {
    for (double b : {op_start_[i], op_start_[i] + opDuration(ops_[i])}) {
      if (b < frame_.time - kTimeEpsilon) previous = std::max(previous, b);
    }
  }
  return previous;
}

bool PlanPlayback::play() {
  if (playing_ || duration_ <= 0.0) return false;
  playing_ = true;
  if (frame_.time < duration_ - kTimeEpsilon) return false;
  seek(0.0);
  return true;
}

bool PlanPlayback::advance(double wall_seconds) {
  if (!playing_) return false;
  const double t = std::min(frame_.time + wall_seconds * speed_, duration_);
  seek(t);
  if (t < duration_) return false;
  playing_ = false;
  return true;
}

bool PlanPlayback::setSpeed(double speed) {
  if (!std::isfinite(speed) || speed <= 0.0 || speed > 1000.0) return false;
  speed_ = speed;
  return true;
}

}  // namespace handey
