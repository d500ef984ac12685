// PlanController: planning Figure 1 in the background with its stages, cancel, playback
// (seek, interpolation, the held part following the tool, markers, play, step), approval,
// and execution on the simulated robot refused until approved and while stale.

#include "ui/controllers/plan_controller.hpp"

#include <gtest/gtest.h>

#include <QCoreApplication>
#include <QSignalSpy>
#include <QTest>
#include <algorithm>
#include <limits>
#include <vector>

#include "core/robot/scene_arm.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// Guards against a hang only; planning Figure 1 takes well under a second.
constexpr int kWaitMs = 120000;

QCoreApplication& app() {
  static int argc = 1;
  static char name[] = "handey_test_ui_plan";
  static char* argv[] = {name, nullptr};
  static QCoreApplication instance(argc, argv);
  return instance;
}

int findOp(const Plan& plan, PlanOp::Kind kind, int from = 0) {
  for (int i = from; i < static_cast<int>(plan.ops.size()); ++i) {
    if (plan.ops[i].kind == kind) return i;
  }
  return -1;
}

double maxAbs(const Eigen::VectorXd& v) { return v.cwiseAbs().maxCoeff(); }

class PlanControllerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    app();
    scene_ = new Scene(loadScene(test::modelPath("scenes/figure1.scene.json")));
    task_ = new Task(loadTask(test::modelPath("tasks/figure1.task.json")));
    arm_ = loadSceneArm(*scene_, false);
  }
  static void TearDownTestSuite() {
    delete scene_;
    delete task_;
    arm_.reset();
  }

  // Plans Figure 1 and waits for the result.
  void planFigure1() {
    QSignalSpy planned(&controller, &PlanController::planned);
    ASSERT_TRUE(controller.plan(*scene_, *task_));
    ASSERT_TRUE(planned.wait(kWaitMs));
    ASSERT_TRUE(planned.last().at(0).toBool()) << controller.plan().failure_reason;
    ASSERT_EQ(controller.plan().status, Plan::Status::Ok);
  }

  static Scene* scene_;
  static Task* task_;
  static ArmModelPtr arm_;
  PlanController controller;
};

Scene* PlanControllerTest::scene_ = nullptr;
Task* PlanControllerTest::task_ = nullptr;
ArmModelPtr PlanControllerTest::arm_;

TEST_F(PlanControllerTest, PlansFigure1InTheBackgroundReportingEveryStage) {
  QSignalSpy planned(&controller, &PlanController::planned);
  QSignalSpy stages(&controller, &PlanController::stageStarted);
  QSignalSpy states(&controller, &PlanController::stateChanged);
  QSignalSpy failed(&controller, &PlanController::failed);
  QSignalSpy errors(&controller, &PlanController::errorOccurred);

  ASSERT_TRUE(controller.plan(*scene_, *task_));
  // It returned with the interpreter still to run: nothing is delivered before the event loop.
  EXPECT_EQ(controller.state(), PlanController::State::Planning);
  EXPECT_TRUE(controller.isBusy());
  EXPECT_EQ(planned.size(), 0);
  EXPECT_FALSE(controller.plan(*scene_, *task_));  // one planning at a time
  EXPECT_EQ(errors.size(), 1);

  ASSERT_TRUE(planned.wait(kWaitMs));
  ASSERT_EQ(planned.size(), 1);
  EXPECT_TRUE(planned.first().at(0).toBool());
  EXPECT_EQ(failed.size(), 0);
  EXPECT_EQ(controller.state(), PlanController::State::Planned);
  EXPECT_FALSE(controller.isBusy());
  ASSERT_TRUE(controller.hasPlan());
  EXPECT_EQ(controller.plan().status, Plan::Status::Ok);
  EXPECT_FALSE(controller.plan().ops.empty());

  QStringList seen;
  for (const QList<QVariant>& args : stages) {
    seen << args.at(0).toString();
    EXPECT_EQ(args.at(1).toInt(), 0);
  }
  EXPECT_EQ(seen, (QStringList{"relations", "sense", "locate", "occupancy", "grasps", "motion",
                               "validate"}));
  ASSERT_EQ(controller.stagesSeen().size(), static_cast<std::size_t>(seen.size()));
  EXPECT_EQ(controller.stagesSeen().front().first, "relations");
  ASSERT_EQ(states.size(), 2);
  EXPECT_EQ(states.at(0).at(0).value<PlanController::State>(), PlanController::State::Planning);
  EXPECT_EQ(states.at(1).at(0).value<PlanController::State>(), PlanController::State::Planned);
}

TEST_F(PlanControllerTest, SeekGivesHomeAtZeroTheLastWaypointAtTheEndAndInterpolatesBetween) {
  ASSERT_NO_FATAL_FAILURE(planFigure1());
  const Plan& plan = controller.plan();
  double total = 0.0;
  int last_move = -1;
  for (int i = 0; i < static_cast<int>(plan.ops.size()); ++i) {
    if (plan.ops[i].kind == PlanOp::Kind::Move) {
      total += plan.ops[i].times.back();
      last_move = i;
    }
  }
  EXPECT_NEAR(controller.duration(), total, 1e-9);
  EXPECT_NEAR(controller.duration(), plan.metrics.duration_s, 1e-6);
  ASSERT_GE(last_move, 0);
  QSignalSpy frames(&controller, &PlanController::frameChanged);

  ASSERT_TRUE(controller.seek(0.0));
  ASSERT_EQ(frames.size(), 1);
  EXPECT_DOUBLE_EQ(frames.last().at(0).toDouble(), 0.0);
  const Eigen::VectorXd home = Eigen::Map<const Eigen::VectorXd>(scene_->robot.home.data(), 6);
  ASSERT_EQ(controller.frame().q.size(), 6);
  EXPECT_LT(maxAbs(controller.frame().q - home), 1e-9);
  EXPECT_TRUE(controller.frame().tool.isApprox(arm_->toolPose(home), 1e-9));

  ASSERT_TRUE(controller.seek(controller.duration() + 5.0));  // clamped to the end
  EXPECT_DOUBLE_EQ(controller.currentTime(), controller.duration());
  EXPECT_LT(maxAbs(controller.frame().q - plan.ops[last_move].path.back()), 1e-12);

  // The middle of a segment of the longest move is halfway between its waypoints.
  int longest = -1;
  for (int i = 0; i < static_cast<int>(plan.ops.size()); ++i) {
    if (plan.ops[i].kind == PlanOp::Kind::Move &&
        (longest < 0 || plan.ops[i].path.size() > plan.ops[longest].path.size()))
      longest = i;
  }
  const PlanOp& move = plan.ops[longest];
  ASSERT_GE(move.path.size(), 3u);
  const std::size_t k = move.path.size() / 2;
  ASSERT_GT(move.times[k + 1], move.times[k]);
  ASSERT_GT(maxAbs(move.path[k + 1] - move.path[k]), 1e-6);
  const double start = controller.opStartTimes()[longest];
  const double quarter = 0.75 * move.times[k] + 0.25 * move.times[k + 1];
  ASSERT_TRUE(controller.seek(start + quarter));
  EXPECT_EQ(controller.frame().op, longest);
  EXPECT_LT(maxAbs(controller.frame().q - (0.75 * move.path[k] + 0.25 * move.path[k + 1])), 1e-9);
  // At a waypoint's time, that waypoint.
  ASSERT_TRUE(controller.seek(start + move.times[k]));
  EXPECT_LT(maxAbs(controller.frame().q - move.path[k]), 1e-9);
  // frameAt does not move the playhead.
  const PlaybackFrame other = controller.frameAt(0.0);
  EXPECT_LT(maxAbs(other.q - home), 1e-9);
  EXPECT_DOUBLE_EQ(controller.currentTime(), start + move.times[k]);
}

TEST_F(PlanControllerTest, TheHeldPartFollowsTheToolBetweenAffixAndUnfix) {
  ASSERT_NO_FATAL_FAILURE(planFigure1());
  const Plan& plan = controller.plan();
  const int affix = findOp(plan, PlanOp::Kind::Affix);
  const int unfix = findOp(plan, PlanOp::Kind::Unfix);
  const int sense = findOp(plan, PlanOp::Kind::Sense);
  ASSERT_GE(sense, 0);
  ASSERT_GT(affix, 0);
  ASSERT_GT(unfix, affix);
  const auto& starts = controller.opStartTimes();
  const Pose& held_in_tool = plan.ops[affix].held_in_tool;

  // Before the grasp: nothing held, A where the localizer found it, the gripper open.
  const int approach = affix - 2;  // move, close, affix
  ASSERT_EQ(plan.ops[approach].kind, PlanOp::Kind::Move);
  const PlaybackFrame before =
      controller.frameAt(starts[approach] + 0.5 * plan.ops[approach].times.back());
  EXPECT_FALSE(before.held.has_value());
  ASSERT_EQ(before.part_poses.count("A"), 1u);
  EXPECT_TRUE(before.part_poses.at("A").isApprox(plan.ops[sense].pose, 1e-12));
  EXPECT_NEAR(before.opening, plan.ops[approach].opening, 1e-12);
  const int close = findOp(plan, PlanOp::Kind::Close);
  ASSERT_GT(close, 0);
  EXPECT_GT(before.opening, plan.ops[close].opening);

  // Every move between affix and unfix carries A with the tool: pose = FK(q) * held_in_tool.
  int carried = 0;
  Eigen::Vector3d first_position = Eigen::Vector3d::Zero();
  double travelled = 0.0;
  for (int i = affix + 1; i < unfix; ++i) {
    const PlanOp& op = plan.ops[i];
    if (op.kind != PlanOp::Kind::Move) continue;
    for (double f : {0.3, 0.6}) {
      const PlaybackFrame frame = controller.frameAt(starts[i] + f * op.times.back());
      ASSERT_TRUE(frame.held.has_value());
      EXPECT_EQ(*frame.held, "A");
      const Pose expected = arm_->toolPose(frame.q) * held_in_tool;
      EXPECT_LT((frame.held_pose.translation() - expected.translation()).norm(), 1e-9);
      EXPECT_LT(rotationDistance(frame.held_pose, expected), 1e-9);
      EXPECT_TRUE(frame.part_poses.at("A").isApprox(frame.held_pose, 1e-12));
      EXPECT_NEAR(frame.opening, plan.ops[close].opening, 1e-12);
      if (carried == 0) first_position = frame.held_pose.translation();
      travelled = std::max(travelled, (frame.held_pose.translation() - first_position).norm());
      ++carried;
    }
  }
  EXPECT_GE(carried, 4);
  EXPECT_GT(travelled, 0.05);  // it really moved with the arm

  // After the release: A stays where it was left, at its goal, while the arm retreats.
  const PlaybackFrame end = controller.frameAt(controller.duration());
  EXPECT_FALSE(end.held.has_value());
  EXPECT_TRUE(end.part_poses.at("A").isApprox(plan.ops[unfix].pose, 1e-12));
  EXPECT_LT(
      (plan.ops[unfix].pose.translation() - plan.task_steps[0].final_pose.translation()).norm(),
      1e-3);
}

TEST_F(PlanControllerTest, MarksTheGraspAndThePlacement) {
  ASSERT_NO_FATAL_FAILURE(planFigure1());
  const Plan& plan = controller.plan();
  const auto& markers = controller.markers();
  ASSERT_EQ(markers.size(), 2u);  // Figure 1 needs no regrasp
  EXPECT_EQ(markers[0].kind, PlanMarker::Kind::Grasp);
  EXPECT_EQ(markers[0].op, findOp(plan, PlanOp::Kind::Affix));
  EXPECT_EQ(markers[0].part, "A");
  EXPECT_EQ(markers[0].label, "grasp A");
  EXPECT_DOUBLE_EQ(markers[0].time, controller.opStartTimes()[markers[0].op]);
  EXPECT_EQ(markers[1].kind, PlanMarker::Kind::Placement);
  EXPECT_EQ(markers[1].label, "A placed");
  EXPECT_LT((markers[1].pose.translation() - plan.task_steps[0].final_pose.translation()).norm(),
            1e-3);
  EXPECT_GT(markers[1].time, markers[0].time);
  // A is taken near where it was located.
  const int sense = findOp(plan, PlanOp::Kind::Sense);
  EXPECT_LT((markers[0].pose.translation() - plan.ops[sense].pose.translation()).norm(), 0.01);
}

TEST_F(PlanControllerTest, PlaysPausesStepsAndRejectsABadSpeed) {
  ASSERT_NO_FATAL_FAILURE(planFigure1());
  QSignalSpy errors(&controller, &PlanController::errorOccurred);
  EXPECT_FALSE(controller.setSpeed(0.0));
  EXPECT_FALSE(controller.setSpeed(-2.0));
  EXPECT_FALSE(controller.setSpeed(std::numeric_limits<double>::quiet_NaN()));
  EXPECT_EQ(errors.size(), 3);
  EXPECT_DOUBLE_EQ(controller.speed(), 1.0);

  // Stepping visits every operation boundary, then stops at the end.
  ASSERT_TRUE(controller.seek(0.0));
  int steps = 0;
  double previous = 0.0;
  while (controller.currentTime() < controller.duration() && steps < 100) {
    ASSERT_TRUE(controller.stepForward());
    EXPECT_GT(controller.currentTime(), previous);
    previous = controller.currentTime();
    ++steps;
  }
  const int moves = static_cast<int>(std::count_if(
      controller.plan().ops.begin(), controller.plan().ops.end(),
      [](const PlanOp& op) { return op.kind == PlanOp::Kind::Move && op.times.back() > 0; }));
  EXPECT_EQ(steps, moves);  // a boundary at the end of each move
  ASSERT_TRUE(controller.stepBackward());
  EXPECT_LT(controller.currentTime(), controller.duration());
  EXPECT_NEAR(controller.currentTime(),
              controller.duration() - controller.plan().ops.back().times.back(), 1e-9);

  // Played fast, it runs to the end by itself with frames in order.
  ASSERT_TRUE(controller.setSpeed(40.0));
  ASSERT_TRUE(controller.seek(0.0));
  QSignalSpy frames(&controller, &PlanController::frameChanged);
  QSignalSpy playing(&controller, &PlanController::playingChanged);
  QSignalSpy finished(&controller, &PlanController::playbackFinished);
  controller.play();
  EXPECT_TRUE(controller.isPlaying());
  ASSERT_TRUE(finished.wait(kWaitMs));
  EXPECT_FALSE(controller.isPlaying());
  EXPECT_DOUBLE_EQ(controller.currentTime(), controller.duration());
  ASSERT_GE(frames.size(), 2);
  for (int i = 1; i < frames.size(); ++i)
    EXPECT_GE(frames.at(i).at(0).toDouble(), frames.at(i - 1).at(0).toDouble());
  ASSERT_EQ(playing.size(), 2);
  EXPECT_TRUE(playing.at(0).at(0).toBool());
  EXPECT_FALSE(playing.at(1).at(0).toBool());

  // Pause holds the playhead.
  ASSERT_TRUE(controller.setSpeed(0.5));
  controller.play();  // from the end it starts over
  EXPECT_DOUBLE_EQ(controller.currentTime(), 0.0);
  controller.pause();
  EXPECT_FALSE(controller.isPlaying());
  const double held = controller.currentTime();
  QTest::qWait(100);
  EXPECT_DOUBLE_EQ(controller.currentTime(), held);
}

TEST_F(PlanControllerTest, CancelRightAfterStartingFailsAsCancelled) {
  QSignalSpy planned(&controller, &PlanController::planned);
  QSignalSpy failed(&controller, &PlanController::failed);
  ASSERT_TRUE(controller.plan(*scene_, *task_));
  controller.cancel();
  ASSERT_TRUE(planned.wait(kWaitMs));
  EXPECT_FALSE(planned.first().at(0).toBool());
  ASSERT_EQ(failed.size(), 1);
  EXPECT_EQ(failed.first().at(0).toString(), "cancelled");
  EXPECT_TRUE(failed.first().at(1).toString().contains("cancelled"));
  ASSERT_TRUE(controller.hasPlan());
  EXPECT_EQ(controller.plan().status, Plan::Status::Failed);
  EXPECT_FALSE(controller.approve());  // a failed plan cannot be approved
  EXPECT_FALSE(controller.canExecute());
  EXPECT_TRUE(controller.executeBlocker().contains("failed at cancelled"));
}

TEST_F(PlanControllerTest, BadTaskIsAFailureWithTheReasonNotACrash) {
  Task ghost = *task_;
  ghost.steps[0].place = "ghost";
  QSignalSpy planned(&controller, &PlanController::planned);
  QSignalSpy failed(&controller, &PlanController::failed);
  QSignalSpy errors(&controller, &PlanController::errorOccurred);
  ASSERT_TRUE(controller.plan(*scene_, ghost));
  ASSERT_TRUE(planned.wait(kWaitMs));
  EXPECT_FALSE(planned.first().at(0).toBool());
  ASSERT_EQ(failed.size(), 1);
  EXPECT_EQ(failed.first().at(0).toString(), "input");
  EXPECT_TRUE(failed.first().at(1).toString().contains("ghost"));
  EXPECT_EQ(errors.size(), 1);
  EXPECT_FALSE(controller.hasPlan());
  EXPECT_EQ(controller.state(), PlanController::State::Empty);
  EXPECT_FALSE(controller.seek(1.0));
}

TEST_F(PlanControllerTest, ExecutionIsRefusedUntilApprovedThenPutsAAtItsGoal) {
  ASSERT_NO_FATAL_FAILURE(planFigure1());
  QSignalSpy executed(&controller, &PlanController::executed);
  QSignalSpy errors(&controller, &PlanController::errorOccurred);
  QSignalSpy approval(&controller, &PlanController::approvalChanged);
  QSignalSpy world(&controller, &PlanController::worldChanged);
  QSignalSpy progress(&controller, &PlanController::executionProgress);

  EXPECT_FALSE(controller.canExecute());
  EXPECT_FALSE(controller.execute());
  ASSERT_EQ(executed.size(), 1);
  ExecutionReport refused = executed.last().at(0).value<ExecutionReport>();
  EXPECT_EQ(refused.status, ExecutionReport::Status::Refused);
  EXPECT_NE(refused.reason.find("not approved"), std::string::npos) << refused.reason;
  EXPECT_EQ(refused.ops_executed, 0);
  EXPECT_EQ(errors.size(), 1);
  EXPECT_EQ(world.size(), 0);
  // The world is untouched: A is still where the scene put it.
  EXPECT_TRUE(controller.world()->body("A").pose.isApprox(scene_->body("A").pose, 1e-12));

  ASSERT_TRUE(controller.approve());
  ASSERT_EQ(approval.size(), 1);
  EXPECT_TRUE(approval.first().at(0).toBool());
  EXPECT_TRUE(controller.canExecute()) << controller.executeBlocker().toStdString();
  ASSERT_TRUE(controller.execute());
  EXPECT_EQ(controller.state(), PlanController::State::Executing);
  ASSERT_TRUE(executed.wait(kWaitMs));
  ASSERT_EQ(executed.size(), 2);
  const ExecutionReport report = executed.last().at(0).value<ExecutionReport>();
  ASSERT_EQ(report.status, ExecutionReport::Status::Completed) << report.reason;
  const int ops = static_cast<int>(controller.plan().ops.size());
  EXPECT_EQ(report.ops_executed, ops);
  EXPECT_EQ(progress.size(), ops);
  EXPECT_EQ(controller.state(), PlanController::State::Executed);
  ASSERT_EQ(world.size(), 1);

  const Scene& after = *controller.world();
  EXPECT_FALSE(after.held().has_value());
  const Pose& goal = controller.plan().task_steps[0].final_pose;
  EXPECT_LT((after.body("A").pose.translation() - goal.translation()).norm(), 1e-3);
  EXPECT_LT((after.body("A").pose.translation() - scene_->poseOf("A_goal").translation()).norm(),
            1e-3);
  // The world has moved on: the plan is stale and does not run twice.
  EXPECT_TRUE(controller.isStale());
  EXPECT_FALSE(controller.execute());
  EXPECT_EQ(executed.last().at(0).value<ExecutionReport>().status,
            ExecutionReport::Status::Refused);
}

TEST_F(PlanControllerTest, AStaleOrRejectedPlanIsRefusedWithTheReason) {
  ASSERT_NO_FATAL_FAILURE(planFigure1());
  ASSERT_TRUE(controller.approve());
  QSignalSpy executed(&controller, &PlanController::executed);
  QSignalSpy approval(&controller, &PlanController::approvalChanged);

  ASSERT_TRUE(controller.reject());
  ASSERT_EQ(approval.size(), 1);
  EXPECT_FALSE(approval.first().at(0).toBool());
  EXPECT_FALSE(controller.execute());
  EXPECT_NE(executed.last().at(0).value<ExecutionReport>().reason.find("rejected"),
            std::string::npos);

  // Approved again, then B is moved in the operator's world: the plan is stale.
  ASSERT_TRUE(controller.approve());
  Scene moved = *scene_;
  Pose b = moved.body("B").pose;
  b.translation().x() += 0.01;
  moved.setPose("B", b);
  QSignalSpy world(&controller, &PlanController::worldChanged);
  controller.setWorld(moved);
  EXPECT_EQ(world.size(), 1);
  EXPECT_TRUE(controller.isStale());
  EXPECT_FALSE(controller.execute());
  const ExecutionReport report = executed.last().at(0).value<ExecutionReport>();
  EXPECT_EQ(report.status, ExecutionReport::Status::Refused);
  EXPECT_NE(report.reason.find("stale"), std::string::npos) << report.reason;
  EXPECT_TRUE(controller.world()->body("B").pose.isApprox(b, 1e-12));  // nothing moved
  EXPECT_FALSE(controller.approve());  // and it cannot be approved any more

  // Back in the world it was made in, it runs.
  controller.setWorld(*scene_);
  EXPECT_FALSE(controller.isStale());
  EXPECT_TRUE(controller.canExecute()) << controller.executeBlocker().toStdString();
}

// Approve, then delete a relation: the approval is withdrawn, Execute is blocked with the
// reason, and it cannot be approved again until it is planned again; the task as it was
// planned (undo) can be approved again.
TEST_F(PlanControllerTest, EditingTheTaskAfterApprovalWithdrawsTheApproval) {
  ASSERT_NO_FATAL_FAILURE(planFigure1());
  ASSERT_TRUE(controller.approve());
  ASSERT_TRUE(controller.canExecute()) << controller.executeBlocker().toStdString();
  QSignalSpy approval(&controller, &PlanController::approvalChanged);
  controller.setTask(*task_);  // the same task: nothing changes
  EXPECT_TRUE(controller.isApproved());
  EXPECT_EQ(approval.size(), 0);

  Task edited = *task_;
  ASSERT_GT(edited.steps[0].relations.size(), 1u);
  edited.steps[0].relations.pop_back();
  controller.setTask(edited);
  ASSERT_EQ(approval.size(), 1);
  EXPECT_FALSE(approval.first().at(0).toBool());
  EXPECT_FALSE(controller.isApproved());
  EXPECT_TRUE(controller.taskEdited());
  EXPECT_EQ(controller.state(), PlanController::State::Planned);
  EXPECT_FALSE(controller.canExecute());
  EXPECT_NE(controller.executeBlocker().toStdString().find("the task was edited"),
            std::string::npos)
      << controller.executeBlocker().toStdString();
  QSignalSpy executed(&controller, &PlanController::executed);
  EXPECT_FALSE(controller.execute());
  ASSERT_EQ(executed.size(), 1);
  EXPECT_EQ(executed.last().at(0).value<ExecutionReport>().ops_executed, 0);
  EXPECT_FALSE(controller.approve());

  controller.setTask(*task_);  // undone
  EXPECT_FALSE(controller.taskEdited());
  EXPECT_TRUE(controller.approve());
  EXPECT_TRUE(controller.canExecute());
}

TEST_F(PlanControllerTest, StagesHaveTimesAndOutcomesAndProgressRisesWithThem) {
  std::vector<double> progress;
  QObject::connect(&controller, &PlanController::stageStarted, &controller,
                   [&] { progress.push_back(controller.planningProgress()); });
  EXPECT_DOUBLE_EQ(controller.planningProgress(), 1.0);  // not planning
  QSignalSpy planned(&controller, &PlanController::planned);
  ASSERT_TRUE(controller.plan(*scene_, *task_));
  EXPECT_EQ(controller.expectedStageCount(), 7);  // six for the one step, and validate
  EXPECT_LT(controller.planningProgress(), 0.01);
  EXPECT_LT(controller.planningTimeMs(), 0.0);
  ASSERT_TRUE(planned.wait(kWaitMs));
  ASSERT_EQ(progress.size(), 7u);
  for (std::size_t i = 1; i < progress.size(); ++i) EXPECT_GT(progress[i], progress[i - 1]);
  EXPECT_LT(progress.back(), 1.0);
  const int count = static_cast<int>(controller.stagesSeen().size());
  double sum = 0.0;
  for (int i = 0; i < count; ++i) {
    EXPECT_GE(controller.stageTimeMs(i), 0.0) << i;
    sum += controller.stageTimeMs(i);
    EXPECT_EQ(controller.stageOutcome(i), "ok");
  }
  EXPECT_GT(controller.planningTimeMs(), 0.0);
  // The stages run back to back: their times add up to the planning's, bar its start.
  EXPECT_LE(sum, controller.planningTimeMs() + 1e-9);
  EXPECT_GT(sum, 0.3 * controller.planningTimeMs());
  EXPECT_LT(controller.stageTimeMs(count), 0.0);
  EXPECT_EQ(controller.stageOutcome(count), "");
}

TEST_F(PlanControllerTest, TheStageUnderWayIsRunningWithNoTimeUntilTheNextBegins) {
  QSignalSpy planned(&controller, &PlanController::planned);
  int checked = 0;
  QObject::connect(&controller, &PlanController::stageStarted, &controller, [&] {
    const int last = static_cast<int>(controller.stagesSeen().size()) - 1;
    if (controller.state() != PlanController::State::Planning) return;
    EXPECT_EQ(controller.stageOutcome(last), "running");
    EXPECT_LT(controller.stageTimeMs(last), 0.0);
    if (last > 0) {
      EXPECT_EQ(controller.stageOutcome(last - 1), "ok");
    }
    ++checked;
  });
  ASSERT_TRUE(controller.plan(*scene_, *task_));
  ASSERT_TRUE(planned.wait(kWaitMs));
  EXPECT_GT(checked, 0);
}

// A plan whose part's pose the map left open (plan.hpp's located_note) says so at its sense.
TEST_F(PlanControllerTest, ASenseWhosePoseTheMapLeftOpenSaysSo) {
  ASSERT_NO_FATAL_FAILURE(planFigure1());
  Plan plan = controller.plan();
  const int sense = findOp(plan, PlanOp::Kind::Sense);
  ASSERT_GE(sense, 0);
  EXPECT_FALSE(controller.operationText(sense).contains("distinct poses"));
  ASSERT_EQ(plan.task_steps.size(), 1u);
  plan.task_steps[0].located_note = "2 distinct poses of A explain the depth map as well";
  ASSERT_TRUE(controller.setPlan(*scene_, plan));
  EXPECT_TRUE(controller.operationText(sense).contains("2 distinct poses of A"))
      << controller.operationText(sense).toStdString();
}

TEST_F(PlanControllerTest, OperationsReadInWordsAndThePlanIsSavedAsAPlanFile) {
  EXPECT_FALSE(controller.savePlan(QString::fromStdString(test::tempDir() + "/none.plan.json")));
  ASSERT_NO_FATAL_FAILURE(planFigure1());
  const Plan& plan = controller.plan();
  const int sense = findOp(plan, PlanOp::Kind::Sense);
  const int affix = findOp(plan, PlanOp::Kind::Affix);
  const int unfix = findOp(plan, PlanOp::Kind::Unfix);
  ASSERT_GE(sense, 0);
  ASSERT_GT(affix, sense);
  ASSERT_GT(unfix, affix);
  EXPECT_TRUE(controller.operationText(sense).contains("locate A"));
  EXPECT_TRUE(controller.operationText(affix).contains("grip A"));
  EXPECT_TRUE(controller.operationText(unfix).contains("release A"));
  const int held_move = findOp(plan, PlanOp::Kind::Move, affix);
  ASSERT_GT(held_move, affix);
  const QString move = controller.operationText(held_move);
  EXPECT_TRUE(move.contains("move (" + QString::fromStdString(plan.ops[held_move].purpose)))
      << move.toStdString();
  EXPECT_TRUE(move.contains("holding A")) << move.toStdString();
  EXPECT_TRUE(move.startsWith(QString("%1 of %2").arg(held_move + 1).arg(plan.ops.size())));
  EXPECT_EQ(controller.operationText(-1), "");
  EXPECT_EQ(controller.operationText(static_cast<int>(plan.ops.size())), "");

  const std::string path = test::tempDir() + "/figure1.plan.json";
  QSignalSpy errors(&controller, &PlanController::errorOccurred);
  ASSERT_TRUE(controller.savePlan(QString::fromStdString(path)));
  EXPECT_EQ(planDigest(loadPlan(path)), planDigest(plan));
  EXPECT_FALSE(controller.savePlan(QString::fromStdString(test::tempDir() + "/no/dir/p.json")));
  ASSERT_EQ(errors.size(), 1);
  EXPECT_TRUE(errors.last().at(0).toString().contains("no/dir/p.json"));
}

}  // namespace
}  // namespace handey
