#include "core/task/interpreter.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/common/error.hpp"
#include "core/exec/execute.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/geometry/symmetry.hpp"
#include "core/task/plan.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }
Scene regraspCell() { return loadScene(test::modelPath("scenes/regrasp.scene.json")); }
Task taskFile(const std::string& name) { return loadTask(test::modelPath("tasks/" + name)); }

int count(const Plan& plan, PlanOp::Kind kind) {
  int n = 0;
  for (const PlanOp& op : plan.ops) n += op.kind == kind ? 1 : 0;
  return n;
}

// Where each part is left (the last unfix of it).
std::map<std::string, Pose> leftAt(const Plan& plan) {
  std::map<std::string, Pose> out;
  for (const PlanOp& op : plan.ops) {
    if (op.kind == PlanOp::Kind::Unfix) out[op.part] = op.pose;
  }
  return out;
}

void expectNear(const Pose& a, const Pose& b) {
  EXPECT_LT((a.translation() - b.translation()).norm(), 0.0005);
  EXPECT_LT(rotationDistance(a, b), 0.05 * M_PI / 180.0);
}

// The same solid: `a` is `b` through one of the part's symmetries (a goal the interpreter may
// reach by any of them).
void expectSameSolid(const Scene& scene, const std::string& part, const Pose& a, const Pose& b) {
  double best = 1e9;
  for (const Pose& t : symmetryTransforms(*scene.body(part).geometry)) {
    const Pose e = b * t;
    if ((a.translation() - e.translation()).norm() < 0.0005)
      best = std::min(best, rotationDistance(a, e));
  }
  EXPECT_LT(best, 0.05 * M_PI / 180.0);
}

// Structure every plan must have: moves continue one another, the gripper closes before an
// affix and opens before an unfix, and no part is held at the end.
void expectWellFormed(const Plan& plan) {
  std::optional<Eigen::VectorXd> q;
  std::string held;
  PlanOp::Kind previous = PlanOp::Kind::Sense;
  for (size_t k = 0; k < plan.ops.size(); ++k) {
    const PlanOp& op = plan.ops[k];
    switch (op.kind) {
      case PlanOp::Kind::Move:
        ASSERT_GE(op.path.size(), 2u) << "op " << k;
        ASSERT_EQ(op.times.size(), op.path.size()) << "op " << k;
        if (q) {
          EXPECT_LT((op.path.front() - *q).cwiseAbs().maxCoeff(), 1e-9) << "op " << k;
        }
        q = op.path.back();
        EXPECT_EQ(op.part, held) << "op " << k;
        break;
      case PlanOp::Kind::Affix:
        EXPECT_EQ(previous, PlanOp::Kind::Close) << "op " << k;
        EXPECT_TRUE(held.empty());
        held = op.part;
        break;
      case PlanOp::Kind::Unfix:
        EXPECT_EQ(previous, PlanOp::Kind::Open) << "op " << k;
        EXPECT_EQ(op.part, held);
        held.clear();
        break;
      default:
        break;
    }
    previous = op.kind;
  }
  EXPECT_TRUE(held.empty());
}

TEST(Interpreter, TheFigure1TaskPlansAndPutsAInItsPlace) {
  const Scene scene = figure1();
  const Task task = taskFile("figure1.task.json");
  std::vector<std::string> stages;
  InterpreterOptions options;
  options.progress = [&](const std::string& stage, int) { stages.push_back(stage); };
  const Plan plan = planTask(scene, task, options, "figure1.scene.json", "figure1.task.json");
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failed_stage << ": " << plan.failure_reason;
  expectWellFormed(plan);
  ASSERT_EQ(plan.task_steps.size(), 1u);
  EXPECT_EQ(plan.task_steps[0].regrasps, 0);
  EXPECT_EQ(plan.ops.front().kind, PlanOp::Kind::Sense);
  // Found where it is, put where the relations say.
  expectNear(plan.task_steps[0].located_pose, scene.body("A").pose);
  const SolveReport solved = solveStep(scene, task, 0);
  expectNear(leftAt(plan).at("A"), solved.pose_world);
  EXPECT_EQ(count(plan, PlanOp::Kind::Affix), 1);
  EXPECT_GT(plan.metrics.duration_s, 0.0);
  EXPECT_GT(plan.metrics.joint_travel, 0.0);
  EXPECT_EQ(plan.scene_fingerprint, sceneFingerprint(scene));
  EXPECT_EQ(stages.front(), "relations");
  EXPECT_NE(std::find(stages.begin(), stages.end(), "locate"), stages.end());
  // The chosen grasp's cost is reported.
  EXPECT_GT(plan.task_steps[0].cost_duration, 0.0);
}

TEST(Interpreter, APlanFileRoundTrips) {
  const Plan plan = planTask(figure1(), taskFile("figure1.task.json"));
  ASSERT_EQ(plan.status, Plan::Status::Ok);
  const std::string path = test::tempDir() + "/figure1.plan.json";
  savePlan(plan, path);
  const Plan back = loadPlan(path);
  // The same plan (poses to rounding: roll-pitch-yaw angles in the file), the same digest.
  EXPECT_EQ(planDigest(back), planDigest(plan));
  ASSERT_EQ(back.ops.size(), plan.ops.size());
  for (size_t k = 0; k < plan.ops.size(); ++k) {
    const PlanOp& a = plan.ops[k];
    const PlanOp& b = back.ops[k];
    EXPECT_EQ(a.kind, b.kind);
    EXPECT_EQ(a.purpose, b.purpose);
    EXPECT_EQ(a.part, b.part);
    EXPECT_EQ(a.contacts, b.contacts);
    ASSERT_EQ(a.path.size(), b.path.size());
    for (size_t i = 0; i < a.path.size(); ++i) EXPECT_EQ(a.path[i], b.path[i]);
    EXPECT_EQ(a.times, b.times);
    EXPECT_TRUE(a.held_in_tool.isApprox(b.held_in_tool, 1e-12));
    EXPECT_TRUE(a.pose.isApprox(b.pose, 1e-12));
  }
  EXPECT_EQ(back.metrics.duration_s, plan.metrics.duration_s);
  EXPECT_EQ(back.scene_fingerprint, plan.scene_fingerprint);
  // Written again, read again: nothing moves any more.
  savePlan(back, path);
  EXPECT_EQ(planToJson(loadPlan(path)), planToJson(back));
}

// Part A upside down on the table (its chamfer against it): the map cannot tell it from its
// half turn. The plan goes ahead with the localizer's best and says so, with the turn of a
// second look that would tell them apart; the note survives the plan file. Figure 1's A, seen
// plainly, has no such note.
TEST(Interpreter, APoseTheMapCannotTellFromItsHalfTurnIsSaidInThePlan) {
  Scene scene = figure1();
  for (const char* c : {"clutter_1", "clutter_2", "clutter_3"}) scene.removeBody(c);
  scene.setPose("A", poseFromXyzRpy(Eigen::Vector3d(0.52, -0.05, 0.048),
                                    Eigen::Vector3d(3.14159265358979323846, 0.0, 0.5)));
  const Plan plan = planTask(scene, taskFile("figure1.task.json"));
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failed_stage << ": " << plan.failure_reason;
  ASSERT_EQ(plan.task_steps.size(), 1u);
  const PlannedStep& step = plan.task_steps[0];
  EXPECT_EQ(step.located_alternatives, 1);
  EXPECT_NE(step.located_note.find("2 distinct poses of A"), std::string::npos)
      << step.located_note;
  EXPECT_NE(step.located_note.find("second look"), std::string::npos) << step.located_note;
  const std::string path = test::tempDir() + "/upside_down.plan.json";
  savePlan(plan, path);
  const Plan back = loadPlan(path);
  EXPECT_EQ(back.task_steps[0].located_note, step.located_note);
  EXPECT_EQ(back.task_steps[0].located_alternatives, 1);
  EXPECT_EQ(planDigest(back), planDigest(plan));
  // A negative count in the file is refused, naming the field.
  std::string text;
  {
    std::ifstream in(path);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string key = "\"located_alternatives\": 1";
  const size_t at = text.find(key);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, key.size(), "\"located_alternatives\": -1");
  const std::string bad = test::tempDir() + "/negative.plan.json";
  std::ofstream(bad) << text;
  test::expectError([&] { loadPlan(bad); }, bad, "task_steps[0].located_alternatives", ">= 0");

  const Plan plain = planTask(figure1(), taskFile("figure1.task.json"));
  ASSERT_EQ(plain.status, Plan::Status::Ok);
  EXPECT_EQ(plain.task_steps[0].located_alternatives, 0);
  EXPECT_TRUE(plain.task_steps[0].located_note.empty());
}

TEST(Interpreter, ATaskWhoseOnlyAssemblyGraspsAreUnderThePartRegrasps) {
  const Scene scene = regraspCell();
  const Task task = taskFile("regrasp_block_1.task.json");
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failed_stage << ": " << plan.failure_reason;
  expectWellFormed(plan);
  EXPECT_EQ(plan.task_steps[0].regrasps, 1);
  EXPECT_EQ(count(plan, PlanOp::Kind::Affix), 2);  // picked up twice
  expectSameSolid(scene, "block_1", leftAt(plan).at("block_1"),
                  solveStep(scene, task, 0).pose_world);
  // The put-down is in the regrasp area.
  int in_area = 0;
  for (const PlanOp& op : plan.ops) {
    if (op.kind == PlanOp::Kind::Unfix && scene.regrasp_area.contains(op.pose.translation()))
      ++in_area;
  }
  EXPECT_EQ(in_area, 1);
}

TEST(Interpreter, TwoRegraspsWhenOneIsNotEnough) {
  const Plan plan = planTask(regraspCell(), taskFile("regrasp_block_2.task.json"));
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failed_stage << ": " << plan.failure_reason;
  expectWellFormed(plan);
  EXPECT_EQ(plan.task_steps[0].regrasps, 2);
  EXPECT_EQ(count(plan, PlanOp::Kind::Affix), 3);
}

TEST(Interpreter, TwoStepsEachStartFromTheWorldThePreviousLeft) {
  const Scene scene = regraspCell();
  const Task task = taskFile("regrasp_two_steps.task.json");
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failed_stage << ": " << plan.failure_reason;
  expectWellFormed(plan);
  ASSERT_EQ(plan.task_steps.size(), 2u);
  EXPECT_EQ(count(plan, PlanOp::Kind::Sense), 2);
  const std::map<std::string, Pose> left = leftAt(plan);
  expectNear(left.at("block_1"), solveStep(scene, task, 0).pose_world);
  // Step 1 is solved in the world after step 0 (the tray has not moved, so the same).
  Scene after = scene;
  after.setPose("block_1", left.at("block_1"));
  expectNear(left.at("block_3"), solveStep(after, task, 1).pose_world);
  // The second step's first move starts where the first step ended.
  int last_step0 = -1, first_step1 = -1;
  for (size_t k = 0; k < plan.ops.size(); ++k) {
    if (plan.ops[k].kind != PlanOp::Kind::Move) continue;
    if (plan.ops[k].task_step == 0) last_step0 = static_cast<int>(k);
    if (plan.ops[k].task_step == 1 && first_step1 < 0) first_step1 = static_cast<int>(k);
  }
  ASSERT_GE(last_step0, 0);
  ASSERT_GE(first_step1, 0);
  EXPECT_LT((plan.ops[static_cast<size_t>(first_step1)].path.front() -
             plan.ops[static_cast<size_t>(last_step0)].path.back())
                .norm(),
            1e-9);
}

TEST(Interpreter, ABlockedSlotFailsAtTheGoalWithTheBodyNamed) {
  Scene scene = figure1();
  const Task task = taskFile("figure1.task.json");
  const SolveReport solved = solveStep(scene, task, 0);
  // A box in B's groove, where A must go.
  test::addBox(scene, "blocker", BodyRole::Obstacle, Eigen::Vector3d(0.02, 0.02, 0.02),
               solved.pose_world * test::translation(0.03, 0.01, 0.012));
  const Plan plan = planTask(scene, task);
  EXPECT_EQ(plan.status, Plan::Status::Failed);
  EXPECT_EQ(plan.failed_stage, "goal");
  EXPECT_NE(plan.failure_reason.find("blocker"), std::string::npos) << plan.failure_reason;
  EXPECT_TRUE(plan.ops.empty());
  EXPECT_EQ(plan.outcome(), StageStatus::NoSolution);
}

TEST(Interpreter, AnImpossibleRegraspSaysWhichGraspsPickAndWhichAssemble) {
  const Plan plan = planTask(regraspCell(), taskFile("regrasp_block_3.task.json"));
  EXPECT_EQ(plan.status, Plan::Status::Failed);
  EXPECT_EQ(plan.failed_stage, "regrasp");
  EXPECT_NE(plan.failure_reason.find("pick the part up"), std::string::npos) << plan.failure_reason;
  EXPECT_NE(plan.failure_reason.find("permit the assembly"), std::string::npos);
  // Every grasp that was refused is listed with its reason.
  bool blocks = false;
  for (const Rejection& r : plan.rejected) {
    EXPECT_FALSE(r.reason.empty());
    blocks = blocks || r.reason.find("blocks the assembly") != std::string::npos;
  }
  EXPECT_TRUE(blocks);
}

TEST(Interpreter, CancellingStopsAtTheNextStage) {
  std::atomic<bool> cancel{false};
  InterpreterOptions options;
  options.stop = StopCondition::after(0.0, &cancel);
  options.progress = [&](const std::string& stage, int) {
    if (stage == "locate") cancel = true;
  };
  const Plan plan = planTask(figure1(), taskFile("figure1.task.json"), options);
  EXPECT_EQ(plan.status, Plan::Status::Failed);
  EXPECT_EQ(plan.failed_stage, "cancelled");
  EXPECT_EQ(plan.outcome(), StageStatus::Cancelled);
}

TEST(Interpreter, ATimeLimitThatRunsOutIsATimeoutNotANoSolution) {
  InterpreterOptions options;
  options.time_limit_s = 0.05;
  // The limit passes during the first locate (tens of milliseconds on any machine); the
  // stages after it see it.
  options.progress = [](const std::string& stage, int) {
    if (stage == "locate") std::this_thread::sleep_for(std::chrono::milliseconds(80));
  };
  const Plan plan = planTask(figure1(), taskFile("figure1.task.json"), options);
  EXPECT_EQ(plan.status, Plan::Status::Failed);
  EXPECT_EQ(plan.failed_stage, "timeout");
  EXPECT_NE(plan.failure_reason.find("the time limit of 0.05 s ran out"), std::string::npos)
      << plan.failure_reason;
  EXPECT_EQ(plan.outcome(), StageStatus::Timeout);
  // With time enough the same task is planned.
  options.time_limit_s = 600.0;
  options.progress = nullptr;
  EXPECT_EQ(planTask(figure1(), taskFile("figure1.task.json"), options).outcome(), StageStatus::Ok);
}

TEST(Interpreter, TheFigure1PlanExecutesInSimulationAndAEndsInItsPlace) {
  const Scene scene = figure1();
  const Task task = taskFile("figure1.task.json");
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Ok);
  EXPECT_TRUE(validatePlan(scene, task, plan).ok);
  Scene world = scene;
  SimulatedRobot robot(scene);
  const ExecutionReport report = execute(plan, approve(plan), world, robot);
  ASSERT_EQ(report.status, ExecutionReport::Status::Completed) << report.reason;
  EXPECT_EQ(report.ops_executed, static_cast<int>(plan.ops.size()));
  EXPECT_FALSE(world.held().has_value());
  // A is where the relations put it, up to how well it was located (the robot grips the real
  // part, the plan was made for the located one).
  const Pose goal = solveStep(scene, task, 0).pose_world;
  const Pose& a = robot.world().body("A").pose;  // the simulated truth
  EXPECT_LT((a.translation() - goal.translation()).norm(), 0.001);
  EXPECT_LT(rotationDistance(a, goal), 0.5 * M_PI / 180.0);
  // Executing it again is refused: the world has changed.
  EXPECT_EQ(execute(plan, approve(plan), world, robot).status, ExecutionReport::Status::Refused);
}

TEST(Interpreter, ATaskNamingAMissingPartIsBadInput) {
  Task task = taskFile("figure1.task.json");
  task.steps[0].place = "Z";
  test::expectError([&] { planTask(figure1(), task); }, task.source, "steps[0].place",
                    "no part named 'Z'");
}

TEST(PlanCli, PlanPrintsThePlanAndFailsWithTheStage) {
  const std::string out = test::tempDir() + "/p.plan.json";
  const test::CliResult ok =
      test::runCli("plan --scene " + test::modelPath("scenes/figure1.scene.json") + " --task " +
                   test::modelPath("tasks/figure1.task.json") + " --out " + out);
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const Plan plan = loadPlan(out);
  EXPECT_EQ(plan.status, Plan::Status::Ok);
  EXPECT_TRUE(ok.out.empty());  // --out: the plan goes to the file
  std::ifstream in(out);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["format"], "handey-plan/1");
  for (const char* key :
       {"final_pose", "located_pose", "grasp", "regrasps", "steps", "metrics", "timing_ms"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  const test::CliResult none =
      test::runCli("plan --scene " + test::modelPath("scenes/regrasp.scene.json") + " --task " +
                   test::modelPath("tasks/regrasp_block_3.task.json"));
  EXPECT_EQ(none.exit_code, 1) << none.err;
  const nlohmann::json f = nlohmann::json::parse(none.out);
  EXPECT_EQ(f["status"], "failed");
  EXPECT_EQ(f["failure"]["stage"], "regrasp");
  EXPECT_FALSE(f["failure"]["rejected"].empty());
}

TEST(PlanCli, InconsistentRelationsAndTruncatedPlansAreReported) {
  // A task whose relations cannot hold together: exit 1 at the relations stage.
  const std::string dir = test::tempDir();
  Task task = taskFile("figure1.task.json");
  Relation contra = task.steps[0].relations[2];  // parallel, same sense
  contra.sense = Sense::Opposite;
  task.steps[0].relations.push_back(contra);
  saveTask(task, dir + "/bad.task.json");
  const test::CliResult r =
      test::runCli("plan --scene " + test::modelPath("scenes/figure1.scene.json") + " --task " +
                   dir + "/bad.task.json");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("bad.task.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("steps[0].relations"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("inconsistent"), std::string::npos) << r.err;
  // A task naming a part the scene does not have.
  Task missing = taskFile("figure1.task.json");
  missing.steps[0].place = "Z";
  saveTask(missing, dir + "/missing.task.json");
  const test::CliResult m =
      test::runCli("plan --scene " + test::modelPath("scenes/figure1.scene.json") + " --task " +
                   dir + "/missing.task.json");
  EXPECT_EQ(m.exit_code, 2) << m.err;
  EXPECT_NE(m.err.find("steps[0].place"), std::string::npos) << m.err;
  // A plan validated or executed in a scene it was not made for.
  const std::string plan_file = dir + "/figure1.plan.json";
  savePlan(planTask(figure1(), taskFile("figure1.task.json"), {}, "",
                    test::modelPath("tasks/figure1.task.json")),
           plan_file);
  for (const char* command : {"validate", "execute --approve"}) {
    const test::CliResult other =
        test::runCli(std::string(command) + " --scene " +
                     test::modelPath("scenes/regrasp.scene.json") + " --plan " + plan_file);
    EXPECT_EQ(other.exit_code, 2) << command << ": " << other.err;
    EXPECT_NE(other.err.find("made for another scene"), std::string::npos) << other.err;
  }
  // A truncated plan file names the file.
  const std::string text = planToJson(planTask(figure1(), taskFile("figure1.task.json")));
  try {
    parsePlan(text.substr(0, text.size() / 2), "cut.plan.json");
    ADD_FAILURE() << "a truncated plan was read";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "cut.plan.json");
    EXPECT_NE(std::string(e.what()).find("cut.plan.json"), std::string::npos) << e.what();
  }
}

TEST(PlanCli, BenchPlanRunsASuiteAndReportsEveryTask) {
  // Two tasks of the bundled suite: a Figure-1 layout and one that needs two regrasps.
  const std::string dir = test::tempDir();
  const std::string bench = test::modelPath("bench");
  std::ofstream(dir + "/suite.json")
      << "{\"format\": \"handey-bench-suite/1\", \"tasks\": ["
      << "{\"name\": \"f\", \"scene\": \"" << bench << "/figure1_03.scene.json\", \"task\": \""
      << test::modelPath("tasks/figure1.task.json") << "\", \"regrasps\": 0},"
      << "{\"name\": \"r\", \"scene\": \"" << bench << "/regrasp_01.scene.json\", \"task\": \""
      << test::modelPath("tasks/regrasp_block_2.task.json") << "\", \"regrasps\": 2}]}";
  const test::CliResult r = test::runCli("bench plan --suite " + dir + "/suite.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["tasks"], 2);
  EXPECT_EQ(j["planned"], 2);
  EXPECT_EQ(j["valid"], 2);
  EXPECT_EQ(j["regrasps_as_expected"], 2);
  EXPECT_EQ(j["results"][1]["regrasps"], 2);
  EXPECT_TRUE(j["median_stage_ms"].contains("locate"));
  // The bundled suite lists at least 20 tasks, five or more with regrasps, all present.
  std::ifstream in(bench + "/suite.json");
  const nlohmann::json suite = nlohmann::json::parse(in);
  int regrasp_tasks = 0;
  for (const auto& t : suite["tasks"]) {
    regrasp_tasks += t["regrasps"].get<int>() > 0 ? 1 : 0;
    EXPECT_TRUE(std::ifstream(bench + "/" + t["scene"].get<std::string>()).good()) << t.dump();
    EXPECT_TRUE(std::ifstream(bench + "/" + t["task"].get<std::string>()).good()) << t.dump();
  }
  EXPECT_GE(suite["tasks"].size(), 20u);
  EXPECT_GE(regrasp_tasks, 5);
  const test::CliResult missing = test::runCli("bench plan --suite " + dir + "/none.json");
  EXPECT_EQ(missing.exit_code, 2);
}

TEST(PlanCli, PlanUsesAGivenDepthMap) {
  const std::string dir = test::tempDir();
  const std::string scene = test::modelPath("scenes/figure1.scene.json");
  ASSERT_EQ(test::runCli("render-depth --scene " + scene + " --out " + dir + "/d.png --camera " +
                         dir + "/d.json --seed 3")
                .exit_code,
            0);
  const test::CliResult r = test::runCli("plan --scene " + scene + " --task " +
                                         test::modelPath("tasks/figure1.task.json") + " --depth " +
                                         dir + "/d.png --camera " + dir + "/d.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "ok");
  // A map without A in it: not found, at the locate stage.
  Scene empty = loadScene(scene);
  empty.removeBody("A");
  saveScene(empty, dir + "/no_a.scene.json");
  ASSERT_EQ(test::runCli("render-depth --scene " + dir + "/no_a.scene.json --out " + dir +
                         "/e.png --camera " + dir + "/e.json")
                .exit_code,
            0);
  const test::CliResult none = test::runCli(
      "plan --scene " + scene + " --task " + test::modelPath("tasks/figure1.task.json") +
      " --depth " + dir + "/e.png --camera " + dir + "/e.json");
  EXPECT_EQ(none.exit_code, 1) << none.err;
  EXPECT_EQ(nlohmann::json::parse(none.out)["failure"]["stage"], "locate");
  // Half of the pair is a usage error.
  EXPECT_EQ(test::runCli("plan --scene " + scene + " --task " +
                         test::modelPath("tasks/figure1.task.json") + " --depth " + dir + "/d.png")
                .exit_code,
            2);
}

}  // namespace
}  // namespace handey
