#pragma once
// Playing a plan back: the timeline of its operations, the workcell's state (arm, gripper,
// held part, every part's pose) at any time of it, the operation boundaries to step between,
// the instants worth marking, and a playhead that plays at a speed or is paused. No clock of
// its own: whoever drives it says how much wall-clock time has passed.

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/robot/arm_model.hpp"
#include "core/task/plan.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// The state of the workcell at one instant of the plan's playback.
struct PlaybackFrame {
  double time = 0.0;                ///< seconds from the plan's start
  int op = -1;                      ///< the operation in progress (or the last one done), -1: none
  Eigen::VectorXd q;                ///< arm configuration
  Pose tool = Pose::Identity();     ///< tool link pose in the world, FK(q)
  double opening = 0.0;             ///< gripper opening (m)
  std::optional<std::string> held;  ///< the part in the gripper
  Pose held_pose = Pose::Identity();  ///< held part in the world: FK(q) * held_in_tool
  /// World pose of every part, as the plan has moved them so far (located, held, put down).
  std::map<std::string, Pose> part_poses;
};

/// An instant of the plan worth marking on the timeline and in the 3-D view.
struct PlaybackMarker {
  enum class Kind {
    Grasp,             ///< the part is affixed to the gripper (pose: the part where it is taken)
    RegraspPlacement,  ///< put down in the regrasp area to be taken again (pose: where)
    Placement,         ///< put down at its goal, the last release of a task step
  };
  Kind kind = Kind::Grasp;
  double time = 0.0;
  int op = 0;
  int task_step = 0;
  std::string part;
  Pose pose = Pose::Identity();  ///< the part in the world
  std::string label;             ///< "grasp A", "regrasp placement of A", "A placed"
};
const char* toString(PlaybackMarker::Kind kind);

class PlanPlayback {
 public:
  /// Takes `plan` (copied), made in `world`, and builds its timeline: a move lasts its path's
  /// time, the other operations an instant. `arm` (may be null) gives the tool pose of each
  /// frame. The playhead is not moved (seek to show the plan) and playing is not stopped.
  void load(const Plan& plan, const Scene& world, ArmModelPtr arm);
  /// Forgets the plan: no timeline, duration 0. The playhead's frame and the world's frame
  /// before the plan are kept as they were (what is shown until the next plan).
  void unload();
  bool loaded() const { return loaded_; }

  /// Total robot time of the plan (s); 0 without a plan.
  double duration() const { return duration_; }
  /// Start time (s) of each operation.
  const std::vector<double>& opStartTimes() const { return op_start_; }
  const std::vector<PlaybackMarker>& markers() const { return markers_; }
  /// The state at time t (clamped into [0, duration]) without moving the playhead; without a
  /// plan, the world before the last one.
  PlaybackFrame frameAt(double t) const;

  /// The playhead.
  const PlaybackFrame& frame() const { return frame_; }
  double currentTime() const { return frame_.time; }
  /// Puts the playhead at time t (clamped); false (nothing moves) for a t that is not finite.
  bool seek(double t);
  /// The next operation boundary (start or end) after the playhead, the plan's end when none.
  double nextBoundary() const;
  /// The previous operation boundary before the playhead, 0 when none.
  double previousBoundary() const;

  bool isPlaying() const { return playing_; }
  /// Starts playing; from the start when the playhead is at the end (then returns true: the
  /// playhead moved). Nothing happens (false) while playing or for a plan without motion.
  bool play();
  void pause() { playing_ = false; }
  /// While playing, moves the playhead by `wall_seconds` times the speed, up to the end, where
  /// playing stops; returns whether the end is reached. Nothing happens (false) when paused.
  bool advance(double wall_seconds);
  /// Robot seconds per wall-clock second.
  double speed() const { return speed_; }
  /// false (speed unchanged) unless speed is in (0, 1000].
  bool setSpeed(double speed);

 private:
  bool loaded_ = false;
  std::vector<PlanOp> ops_;
  ArmModelPtr arm_;
  PlaybackFrame start_frame_;                   ///< the world before the plan's first operation
  Pose start_held_in_tool_ = Pose::Identity();  ///< of a part held before the first operation
  std::vector<double> op_start_;
  std::vector<PlaybackMarker> markers_;
  double duration_ = 0.0;
  PlaybackFrame frame_;
  double speed_ = 1.0;
  bool playing_ = false;
};

}  // namespace handey
