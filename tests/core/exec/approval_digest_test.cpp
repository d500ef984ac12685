// Approvals bound by a cryptographic digest: SHA-256 over the canonical plan
// content, a scene fingerprint that covers the contents of the files the scene loads, the task's
// content in the plan, and the 16-digit digests of earlier versions refused with the reason.

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/common/digest.hpp"
#include "core/exec/execute.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/task/plan.hpp"
#include "core/task/plan_validator.hpp"
#include "core/world/scene_file.hpp"
#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

namespace fs = std::filesystem;

std::string shellQuoted(const std::string& s) { return "'" + s + "'"; }

TEST(Digest, IsSha256) {
  // FIPS 180-2's examples.
  Digest empty;
  EXPECT_EQ(empty.hex(), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  Digest abc;
  abc.add("abc", 3);
  EXPECT_EQ(abc.hex(), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  // hex() does not end it: more can be added, and asking twice gives the same.
  EXPECT_EQ(abc.hex(), abc.hex());
  Digest more = abc;
  more.add("d", 1);
  EXPECT_NE(more.hex(), abc.hex());
  EXPECT_TRUE(Digest::looksLikeDigest(abc.hex()));
  EXPECT_FALSE(Digest::isLegacyDigest(abc.hex()));
  EXPECT_TRUE(Digest::isLegacyDigest("0123456789abcdef"));
  EXPECT_FALSE(Digest::looksLikeDigest("0123456789abcdef"));
  EXPECT_FALSE(Digest::looksLikeDigest(std::string(64, 'g')));
}

TEST(Digest, AFileIsDigestedByItsContentsAndAMissingOneByAMarker) {
  const std::string dir = test::tempDir() + "/digest_files";
  fs::create_directories(dir);
  const std::string path = dir + "/a.txt";
  std::ofstream(path) << "one";
  Digest first;
  first.addFileDigest(path);
  std::ofstream(path, std::ios::app) << " two";  // same name, other contents
  Digest second;
  second.addFileDigest(path);
  EXPECT_NE(first.hex(), second.hex());
  Digest direct;
  direct.addFileContents(path);
  Digest missing;
  missing.addFileDigest(dir + "/none.txt");
  Digest empty_file;
  std::ofstream(dir + "/empty.txt").close();
  empty_file.addFileDigest(dir + "/empty.txt");
  EXPECT_NE(missing.hex(), empty_file.hex());
  // A FIFO is not waited for.
  const std::string fifo = dir + "/fifo";
  fs::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  Digest pipe;
  pipe.addFileContents(fifo);
  pipe.addFileDigest(fifo);
  EXPECT_EQ(pipe.hex().size(), 64u);
}

class ApprovalDigest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    hand_ = std::make_unique<test::HandPlan>(test::makeFigure1HandPlan());
  }
  static void TearDownTestSuite() { hand_.reset(); }
  void SetUp() override { ASSERT_TRUE(hand_->ok) << hand_->why; }
  static std::unique_ptr<test::HandPlan> hand_;
};

std::unique_ptr<test::HandPlan> ApprovalDigest::hand_;

TEST_F(ApprovalDigest, TwoPlansDifferingInOneCharacterOfAFreeTextFieldGetDifferentApprovals) {
  Plan other = hand_->plan;
  ASSERT_FALSE(other.ops[2].purpose.empty());
  other.ops[2].purpose.back() = other.ops[2].purpose.back() == 'x' ? 'y' : 'x';
  EXPECT_EQ(planDigest(hand_->plan).size(), 64u);
  EXPECT_NE(planDigest(other), planDigest(hand_->plan));
  Scene world = hand_->scene;
  SimulatedRobot robot(world);
  const ExecutionReport r = execute(other, approve(hand_->plan), world, robot);
  EXPECT_EQ(r.status, ExecutionReport::Status::Refused);
  EXPECT_NE(r.reason.find("approved for another plan"), std::string::npos) << r.reason;
  EXPECT_EQ(r.ops_executed, 0);
}

TEST_F(ApprovalDigest, AnApprovalByTheOldSixteenDigitDigestIsRefusedWithTheReason) {
  Scene world = hand_->scene;
  SimulatedRobot robot(world);
  const ExecutionReport r = execute(hand_->plan, Approval{"0123456789abcdef"}, world, robot);
  EXPECT_EQ(r.status, ExecutionReport::Status::Refused);
  EXPECT_NE(r.reason.find("16-digit digest"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("approve the plan again"), std::string::npos) << r.reason;
  EXPECT_EQ(r.ops_executed, 0);
  EXPECT_EQ(r.depth_maps, 0);
  // A plan file of an earlier version (its scene fingerprint 16 digits) is refused as well.
  Plan old = hand_->plan;
  old.scene_fingerprint = "fedcba9876543210";
  const ExecutionReport o = execute(old, approve(old), world, robot);
  EXPECT_EQ(o.status, ExecutionReport::Status::Refused);
  EXPECT_NE(o.reason.find("earlier version"), std::string::npos) << o.reason;
  ValidationReport v = validatePlan(hand_->scene, hand_->task, old);
  EXPECT_FALSE(v.ok);
  ASSERT_FALSE(v.problems.empty());
  EXPECT_NE(v.problems.front().find("earlier version"), std::string::npos) << v.problems.front();
}

// The scene's files copied to a folder of their own: the figure-1 scene, its parts, its arm.
std::string copiedFigure1(const std::string& name) {
  const std::string root = test::tempDir() + "/" + name;
  fs::remove_all(root);
  for (const char* folder : {"scenes", "parts", "robots"}) {
    fs::create_directories(root + "/" + folder);
    fs::copy(test::modelPath(folder), root + "/" + folder, fs::copy_options::recursive);
  }
  return root;
}

TEST_F(ApprovalDigest, TheSceneFingerprintCoversTheContentsOfTheMeshesAndTheUrdf) {
  const std::string root = copiedFigure1("fingerprint_files");
  const Scene scene = loadScene(root + "/scenes/figure1.scene.json");
  const std::string before = sceneFingerprint(scene);
  EXPECT_EQ(before.size(), 64u);
  EXPECT_EQ(sceneFingerprint(scene), before);
  // Part B's mesh swapped for another file under the same name.
  fs::copy_file(root + "/parts/part_a.stl", root + "/parts/part_b.stl",
                fs::copy_options::overwrite_existing);
  const std::string swapped = sceneFingerprint(scene);
  EXPECT_NE(swapped, before);
  // The URDF edited (a comment added: the same arm, another file).
  std::ofstream(scene.robot.urdf_resolved, std::ios::app) << "<!-- edited -->\n";
  EXPECT_NE(sceneFingerprint(scene), swapped);
}

// The meshes a URDF names, by a path from its folder and through a package.
TEST(SceneFingerprint, CoversTheMeshesTheUrdfNames) {
  const std::string dir = test::tempDir() + "/fingerprint_urdf";
  fs::create_directories(dir + "/pkg/meshes");
  std::ofstream(dir + "/arm.urdf")
      << "<robot name=\"r\"><link name=\"a\"><collision><geometry><mesh filename=\"near.stl\"/>"
         "</geometry></collision></link><link name=\"b\"><visual><geometry>"
         "<mesh filename=\"package://pkg/meshes/far.stl\" scale=\"1 1 1\"/></geometry></visual>"
         "</link></robot>\n";
  std::ofstream(dir + "/near.stl") << "solid near\nendsolid near\n";
  std::ofstream(dir + "/pkg/meshes/far.stl") << "solid far\nendsolid far\n";
  Scene scene;
  scene.robot.urdf_resolved = dir + "/arm.urdf";
  scene.robot.packages["pkg"] = dir + "/pkg";
  const std::string first = sceneFingerprint(scene);
  std::ofstream(dir + "/near.stl", std::ios::app) << "\n";
  const std::string second = sceneFingerprint(scene);
  EXPECT_NE(second, first);
  std::ofstream(dir + "/pkg/meshes/far.stl", std::ios::app) << "\n";
  EXPECT_NE(sceneFingerprint(scene), second);
}

TEST_F(ApprovalDigest, AnEditedTaskWithdrawsTheApprovalOfItsPlan) {
  const std::string dir = test::tempDir() + "/approval_task";
  fs::create_directories(dir);
  const std::string task_path = dir + "/figure1.task.json";
  saveTask(hand_->task, task_path);
  Plan plan = hand_->plan;
  plan.task = task_path;
  plan.task_fingerprint = taskFingerprint(hand_->task);
  const std::string plan_path = dir + "/figure1.plan.json";
  savePlan(plan, plan_path);
  EXPECT_TRUE(validatePlan(hand_->scene, hand_->task, plan).ok);
  const test::CliResult ok = test::runCli("execute --scene " + shellQuoted(hand_->scene_path) +
                                          " --plan " + shellQuoted(plan_path) + " --approve");
  EXPECT_EQ(ok.exit_code, 0) << ok.err;

  // A relation deleted after the plan was made: the plan's approval does not carry over.
  Task edited = hand_->task;
  ASSERT_GT(edited.steps[0].relations.size(), 1u);
  edited.steps[0].relations.pop_back();
  saveTask(edited, task_path);
  EXPECT_NE(taskFingerprint(edited), plan.task_fingerprint);
  const ValidationReport v = validatePlan(hand_->scene, edited, plan);
  EXPECT_FALSE(v.ok);
  const test::CliResult r = test::runCli("execute --scene " + shellQuoted(hand_->scene_path) +
                                         " --plan " + shellQuoted(plan_path) + " --approve");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("was edited since the plan was made"), std::string::npos) << r.err;
  // Formatting alone is no edit.
  std::ofstream(task_path) << nlohmann::json::parse(taskToJson(hand_->task)).dump(8) << "\n";
  EXPECT_EQ(test::runCli("execute --scene " + shellQuoted(hand_->scene_path) + " --plan " +
                         shellQuoted(plan_path) + " --approve")
                .exit_code,
            0);
}

TEST_F(ApprovalDigest, TheCommandLineRefusesOldAndMalformedApprovedDigests) {
  const std::string dir = test::tempDir() + "/approval_cli";
  fs::create_directories(dir);
  const std::string plan_path = dir + "/figure1.plan.json";
  savePlan(hand_->plan, plan_path);
  const std::string base =
      "execute --scene " + shellQuoted(hand_->scene_path) + " --plan " + shellQuoted(plan_path);
  const test::CliResult old = test::runCli(base + " --approved-digest 0123456789abcdef");
  EXPECT_EQ(old.exit_code, 1) << old.err;
  EXPECT_NE(old.err.find("16-digit digest"), std::string::npos) << old.err;
  const test::CliResult bad = test::runCli(base + " --approved-digest xyz");
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("--approved-digest"), std::string::npos) << bad.err;
  const test::CliResult right =
      test::runCli(base + " --approved-digest " + planDigest(hand_->plan));
  EXPECT_EQ(right.exit_code, 0) << right.err;
}

}  // namespace
}  // namespace handey
