// RelationController: stating the Figure-1 relations by picking faces, editing, deleting, undo
// and redo, each re-solving and emitting the right signals; bad picks rejected; task files.

#include "ui/controllers/relation_controller.hpp"

#include <gtest/gtest.h>

#include <QCoreApplication>
#include <QSignalSpy>
#include <algorithm>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/task/solve_step.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

QCoreApplication& app() {
  static int argc = 1;
  static char name[] = "handey_test_ui_relations";
  static char* argv[] = {name, nullptr};
  static QCoreApplication instance(argc, argv);
  return instance;
}

StepSolution lastSolution(const QSignalSpy& spy) { return spy.last().at(0).value<StepSolution>(); }

std::string writeFile(const std::string& name, const std::string& text) {
  const std::string path = test::tempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

class RelationControllerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    app();
    scene_ = new Scene(loadScene(test::modelPath("scenes/figure1.scene.json")));
  }
  static void TearDownTestSuite() {
    delete scene_;
    scene_ = nullptr;
  }
  void SetUp() override { controller.setScene(*scene_); }

  // The Figure-1 relations of models/tasks/figure1.task.json, stated by picking.
  void stateFigure1() {
    ASSERT_TRUE(controller.setParts("A", "B"));
    const struct {
      RelationType type;
      int a, b;
      Sense sense;
    } relations[] = {{RelationType::Against, 0, 0, Sense::Either},
                     {RelationType::Against, 8, 1, Sense::Either},
                     {RelationType::Parallel, 5, 2, Sense::Same},
                     {RelationType::Against, 9, 3, Sense::Either}};
    for (const auto& r : relations) {
      ASSERT_TRUE(controller.setPickedFace("A", r.a));
      ASSERT_TRUE(controller.setPickedFace("B", r.b));
      ASSERT_TRUE(controller.addRelation(r.type, r.sense));
    }
  }

  static Scene* scene_;
  const QString figure1_task = QString::fromStdString(test::modelPath("tasks/figure1.task.json"));
  RelationController controller;
};

Scene* RelationControllerTest::scene_ = nullptr;

TEST_F(RelationControllerTest, Figure1ByPickingIsFullyPlacedWhereTheCliPutsIt) {
  QSignalSpy changed(&controller, &RelationController::relationsChanged);
  QSignalSpy solved(&controller, &RelationController::solved);
  QSignalSpy errors(&controller, &RelationController::errorOccurred);
  stateFigure1();
  EXPECT_EQ(errors.size(), 0);
  EXPECT_EQ(changed.size(), 5);  // the parts, then four relations
  EXPECT_EQ(solved.size(), 5);   // a solve after every change
  ASSERT_EQ(controller.relationCount(), 4);
  const StepSolution s = lastSolution(solved);
  ASSERT_EQ(s.status, StepSolution::Status::Ok) << s.summary.toStdString();
  EXPECT_TRUE(s.free_dof.empty());
  EXPECT_EQ(controller.solution().status, StepSolution::Status::Ok);

  // The picks were used up by each addRelation.
  EXPECT_FALSE(controller.pickedFaceA().has_value());
  EXPECT_FALSE(controller.pickedFaceB().has_value());

  // The command line, given the task file with the same relations, agrees.
  const test::CliResult cli =
      test::runCli("solve --scene '" + test::modelPath("scenes/figure1.scene.json") + "' --task '" +
                   figure1_task.toStdString() + "'");
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  const nlohmann::json j = nlohmann::json::parse(cli.out);
  ASSERT_EQ(j["status"], "ok");
  const auto xyz = j["pose_world"]["xyz"];
  const auto rpy = j["pose_world"]["rpy"];
  const Pose expected = poseFromXyzRpy(Eigen::Vector3d(xyz[0], xyz[1], xyz[2]),
                                       Eigen::Vector3d(rpy[0], rpy[1], rpy[2]));
  EXPECT_LT((s.a_world.translation() - expected.translation()).norm(), 1e-9);
  EXPECT_LT(rotationDistance(s.a_world, expected), 1e-9);
  // A's goal in Figure 1 is B's frame (the A_goal frame), not where A stands now.
  EXPECT_LT((s.a_world.translation() - scene_->poseOf("A_goal").translation()).norm(), 1e-6);
  EXPECT_GT((s.a_world.translation() - scene_->body("A").pose.translation()).norm(), 0.1);

  // The relation list reads like the CLI's.
  ASSERT_EQ(j["relations"].size(), 4u);
  for (int i = 0; i < 4; ++i)
    EXPECT_EQ(controller.describe(i).toStdString(), j["relations"][i].get<std::string>());
  EXPECT_EQ(controller.describe(0), "face 0 of A against face 0 of B");
  EXPECT_EQ(controller.describe(2), "face 5 of A parallel to face 2 of B (same sense)");
  EXPECT_EQ(controller.describe(4), "");
  EXPECT_EQ(controller.descriptions().size(), 4);
}

TEST_F(RelationControllerTest, PickingEmitsPickChangedAndAddingNeedsBothFaces) {
  ASSERT_TRUE(controller.setParts("A", "B"));
  QSignalSpy picks(&controller, &RelationController::pickChanged);
  QSignalSpy changed(&controller, &RelationController::relationsChanged);
  QSignalSpy errors(&controller, &RelationController::errorOccurred);

  EXPECT_FALSE(controller.addRelation(RelationType::Against));
  ASSERT_EQ(errors.size(), 1);
  EXPECT_TRUE(errors.last().at(0).toString().contains("pick a face of A and a face of B"));
  ASSERT_TRUE(controller.setPickedFace("A", 3));
  EXPECT_EQ(picks.size(), 1);
  EXPECT_EQ(controller.pickedFaceA(), 3);
  EXPECT_FALSE(controller.addRelation(RelationType::Against));
  ASSERT_EQ(errors.size(), 2);
  EXPECT_TRUE(errors.last().at(0).toString().contains("no face of B picked"));
  EXPECT_EQ(changed.size(), 0);
  EXPECT_EQ(controller.relationCount(), 0);

  // A second click on A replaces the first.
  ASSERT_TRUE(controller.setPickedFace("A", 4));
  ASSERT_TRUE(controller.setPickedFace("B", 1));
  EXPECT_EQ(controller.pickedFaceA(), 4);
  EXPECT_EQ(controller.pickedFaceB(), 1);
  ASSERT_TRUE(controller.addRelation(RelationType::Coplanar));
  EXPECT_EQ(changed.size(), 1);
  EXPECT_FALSE(controller.pickedFaceA().has_value());
  EXPECT_EQ(controller.describe(0).left(9), "face 4 of");

  controller.setPickedFace("A", 1);
  controller.clearPicks();
  EXPECT_FALSE(controller.pickedFaceA().has_value());
}

TEST_F(RelationControllerTest, BadPicksAreRejectedAndChangeNothing) {
  ASSERT_TRUE(controller.setParts("A", "B"));
  ASSERT_TRUE(controller.setPickedFace("A", 2));
  QSignalSpy picks(&controller, &RelationController::pickChanged);
  QSignalSpy changed(&controller, &RelationController::relationsChanged);
  QSignalSpy solved(&controller, &RelationController::solved);
  QSignalSpy errors(&controller, &RelationController::errorOccurred);
  const int faces_a = static_cast<int>(scene_->body("A").geometry->faces().size());

  EXPECT_FALSE(controller.setPickedFace("A", faces_a));  // one past the last face
  EXPECT_TRUE(errors.last().at(0).toString().contains(QString("face %1 of A").arg(faces_a)));
  EXPECT_TRUE(errors.last().at(0).toString().contains(QString("0 to %1").arg(faces_a - 1)));
  EXPECT_FALSE(controller.setPickedFace("A", -1));
  EXPECT_FALSE(controller.setPickedFace("table", 0));  // not A or B of this step
  EXPECT_TRUE(errors.last().at(0).toString().contains("table"));
  EXPECT_FALSE(controller.setPickedFace("no_such_body", 0));
  EXPECT_EQ(errors.size(), 4);
  EXPECT_EQ(picks.size(), 0);
  EXPECT_EQ(controller.pickedFaceA(), 2);
  EXPECT_FALSE(controller.pickedFaceB().has_value());

  // Faces given directly, edits and deletes out of range.
  EXPECT_FALSE(controller.addRelationFaces(RelationType::Against, 0, 99));
  EXPECT_TRUE(errors.last().at(0).toString().contains("B has no face 99"));
  ASSERT_TRUE(controller.addRelationFaces(RelationType::Against, 0, 0));
  changed.clear();
  solved.clear();
  const int before = errors.size();
  EXPECT_FALSE(controller.editRelation(1, RelationType::Against, Sense::Either, 0, 0));
  EXPECT_FALSE(controller.editRelation(0, RelationType::Against, Sense::Either, 0, 10));
  EXPECT_FALSE(controller.setRelationFaces(0, -3, 0));
  EXPECT_FALSE(controller.setRelationSense(0, Sense::Same));  // not a parallel relation
  EXPECT_FALSE(controller.removeRelation(5));
  EXPECT_FALSE(controller.removeRelation(-1));
  EXPECT_EQ(errors.size(), before + 6);
  EXPECT_EQ(changed.size(), 0);
  EXPECT_EQ(solved.size(), 0);
  EXPECT_EQ(controller.describe(0), "face 0 of A against face 0 of B");
}

TEST_F(RelationControllerTest, PartsMustBeAPartOnAModelledBody) {
  QSignalSpy errors(&controller, &RelationController::errorOccurred);
  QSignalSpy changed(&controller, &RelationController::relationsChanged);
  EXPECT_FALSE(controller.setParts("table", "B"));  // an obstacle cannot be placed
  EXPECT_TRUE(errors.last().at(0).toString().contains("only parts"));
  EXPECT_FALSE(controller.setParts("A", "clutter_1"));
  EXPECT_TRUE(errors.last().at(0).toString().contains("clutter"));
  EXPECT_FALSE(controller.setParts("A", "A"));
  EXPECT_FALSE(controller.setParts("Z", "B"));
  EXPECT_FALSE(controller.setParts("A", "Z"));
  EXPECT_EQ(errors.size(), 5);
  EXPECT_EQ(changed.size(), 0);
  EXPECT_EQ(controller.partA(), "");

  // A relation naming face 9 of B blocks a change to a B with 6 faces.
  ASSERT_TRUE(controller.setParts("A", "B"));
  ASSERT_TRUE(controller.addRelationFaces(RelationType::Against, 9, 9));
  EXPECT_FALSE(controller.setParts("A", "table"));
  EXPECT_TRUE(errors.last().at(0).toString().contains("table does not have"))
      << errors.last().at(0).toString().toStdString();
  EXPECT_EQ(controller.partB(), "B");
  // Without a scene nothing can be picked.
  RelationController empty;
  QSignalSpy empty_errors(&empty, &RelationController::errorOccurred);
  EXPECT_FALSE(empty.setPickedFace("A", 0));
  EXPECT_FALSE(empty.setParts("A", "B"));
  EXPECT_EQ(empty_errors.size(), 2);
  EXPECT_EQ(empty.solution().status, StepSolution::Status::None);
}

TEST_F(RelationControllerTest, DeletingOneLeavesAFreeTranslationAndUndoRedoReSolve) {
  stateFigure1();
  QSignalSpy changed(&controller, &RelationController::relationsChanged);
  QSignalSpy solved(&controller, &RelationController::solved);
  QSignalSpy history(&controller, &RelationController::historyChanged);

  ASSERT_TRUE(controller.removeRelation(3));  // face 9 of A against face 3 of B
  EXPECT_EQ(changed.size(), 1);
  ASSERT_EQ(solved.size(), 1);
  EXPECT_EQ(history.size(), 1);
  StepSolution s = lastSolution(solved);
  ASSERT_EQ(s.status, StepSolution::Status::Underconstrained) << s.summary.toStdString();
  ASSERT_EQ(s.free_dof.size(), 1u);
  EXPECT_EQ(s.free_dof[0].kind, FreeDof::Kind::Translation);
  EXPECT_NEAR(std::abs(s.free_dof[0].axis.x()), 1.0, 1e-9);
  ASSERT_EQ(s.free_dof_text.size(), 1);
  EXPECT_EQ(s.free_dof_text[0], "translation along (1.000, 0.000, 0.000)");
  EXPECT_TRUE(s.summary.contains("1 degree(s) of freedom")) << s.summary.toStdString();
  EXPECT_EQ(controller.relationCount(), 3);
  EXPECT_EQ(controller.undoText().toStdString(), "delete relation face 9 of A against face 3 of B");

  ASSERT_TRUE(controller.undo());
  EXPECT_EQ(changed.size(), 2);
  EXPECT_EQ(solved.size(), 2);
  EXPECT_EQ(lastSolution(solved).status, StepSolution::Status::Ok);
  EXPECT_EQ(controller.relationCount(), 4);
  EXPECT_EQ(controller.describe(3), "face 9 of A against face 3 of B");
  EXPECT_TRUE(controller.canRedo());
  EXPECT_EQ(controller.redoText().toStdString(), "delete relation face 9 of A against face 3 of B");

  ASSERT_TRUE(controller.redo());
  EXPECT_EQ(solved.size(), 3);
  EXPECT_EQ(lastSolution(solved).status, StepSolution::Status::Underconstrained);
  EXPECT_EQ(controller.relationCount(), 3);
  EXPECT_FALSE(controller.canRedo());
  EXPECT_EQ(history.size(), 3);
}

TEST_F(RelationControllerTest, UndoWalksBackEveryChangeAndANewChangeDropsTheRedo) {
  QSignalSpy errors(&controller, &RelationController::errorOccurred);
  EXPECT_FALSE(controller.canUndo());
  EXPECT_FALSE(controller.undo());
  EXPECT_FALSE(controller.redo());
  EXPECT_EQ(errors.size(), 2);
  stateFigure1();  // five changes
  int undone = 0;
  while (controller.canUndo()) {
    ASSERT_TRUE(controller.undo());
    ++undone;
  }
  EXPECT_EQ(undone, 5);
  EXPECT_EQ(controller.relationCount(), 0);
  EXPECT_EQ(controller.partA(), "");
  EXPECT_EQ(controller.solution().status, StepSolution::Status::None);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(controller.redo());
  EXPECT_EQ(controller.relationCount(), 4);
  EXPECT_EQ(controller.solution().status, StepSolution::Status::Ok);

  ASSERT_TRUE(controller.undo());
  ASSERT_TRUE(controller.undo());
  EXPECT_EQ(controller.relationCount(), 2);
  ASSERT_TRUE(controller.canRedo());
  ASSERT_TRUE(controller.addRelationFaces(RelationType::Against, 9, 3));
  EXPECT_FALSE(controller.canRedo());
  EXPECT_EQ(controller.relationCount(), 3);
  EXPECT_EQ(controller.describe(2), "face 9 of A against face 3 of B");
}

TEST_F(RelationControllerTest, ContradictoryRelationsAreInconsistentWithTheReason) {
  ASSERT_TRUE(controller.setParts("A", "B"));
  ASSERT_TRUE(controller.addRelationFaces(RelationType::Against, 0, 0));
  ASSERT_EQ(controller.solution().status, StepSolution::Status::Underconstrained);
  QSignalSpy solved(&controller, &RelationController::solved);
  // The same two faces cannot be both against (normals opposite) and coplanar (the same).
  ASSERT_TRUE(controller.addRelationFaces(RelationType::Coplanar, 0, 0));
  ASSERT_EQ(solved.size(), 1);
  const StepSolution s = lastSolution(solved);
  ASSERT_EQ(s.status, StepSolution::Status::Inconsistent);
  EXPECT_EQ(s.conflicts, (std::vector<int>{0, 1}));
  EXPECT_TRUE(s.reason.contains("180 degrees")) << s.reason.toStdString();
  EXPECT_TRUE(s.summary.startsWith("relations 1 and 2 cannot hold together"))
      << s.summary.toStdString();
  // Deleting either one resolves it.
  ASSERT_TRUE(controller.removeRelation(0));
  EXPECT_EQ(controller.solution().status, StepSolution::Status::Underconstrained);
}

TEST_F(RelationControllerTest, EditingTypeSenseAndFacesReSolvesAndUndoes) {
  ASSERT_TRUE(controller.loadTask(figure1_task));
  ASSERT_EQ(controller.solution().status, StepSolution::Status::Ok);
  QSignalSpy changed(&controller, &RelationController::relationsChanged);
  QSignalSpy solved(&controller, &RelationController::solved);

  // Opposite sense: A's top would have to face down while its bottom is against B's top.
  ASSERT_TRUE(controller.setRelationSense(2, Sense::Opposite));
  EXPECT_EQ(controller.describe(2), "face 5 of A parallel to face 2 of B (opposite sense)");
  const StepSolution opposite = lastSolution(solved);
  EXPECT_EQ(opposite.status, StepSolution::Status::Inconsistent);
  EXPECT_EQ(std::count(opposite.conflicts.begin(), opposite.conflicts.end(), 2), 1);

  ASSERT_TRUE(controller.setRelationType(2, RelationType::Against));
  EXPECT_EQ(controller.describe(2), "face 5 of A against face 2 of B");
  EXPECT_EQ(controller.relations()[2].type, RelationType::Against);
  EXPECT_EQ(lastSolution(solved).status, StepSolution::Status::Inconsistent);

  // Against the other side wall instead: A's face 10 (+x) against B's face 8 (-x).
  ASSERT_TRUE(controller.undo());
  ASSERT_TRUE(controller.undo());
  EXPECT_EQ(controller.describe(2), "face 5 of A parallel to face 2 of B (same sense)");
  ASSERT_TRUE(controller.setRelationFaces(3, 10, 8));
  EXPECT_EQ(controller.describe(3), "face 10 of A against face 8 of B");
  const StepSolution moved = lastSolution(solved);
  ASSERT_EQ(moved.status, StepSolution::Status::Ok) << moved.summary.toStdString();
  EXPECT_GT((moved.a_world.translation() - scene_->poseOf("A_goal").translation()).norm(), 1e-3);
  // An edit to what is already there is no change.
  const int before = changed.size();
  ASSERT_TRUE(controller.setRelationFaces(3, 10, 8));
  EXPECT_EQ(changed.size(), before);
  EXPECT_EQ(changed.size(), 5);  // two edits, two undos, one edit
  EXPECT_EQ(solved.size(), 5);
}

TEST_F(RelationControllerTest, TheOffsetOfAnAgainstRelationIsEditedAndUndoneNotOfAParallel) {
  ASSERT_NO_FATAL_FAILURE(stateFigure1());
  QSignalSpy solved(&controller, &RelationController::solved);
  QSignalSpy errors(&controller, &RelationController::errorOccurred);
  const Pose before = controller.solution().a_world;
  ASSERT_TRUE(controller.setRelationOffset(0, 0.004));  // A 4 mm off B's face 0
  EXPECT_DOUBLE_EQ(controller.relations()[0].offset, 0.004);
  EXPECT_EQ(solved.size(), 1);
  EXPECT_EQ(controller.solution().status, StepSolution::Status::Ok);
  EXPECT_NEAR((controller.solution().a_world.translation() - before.translation()).norm(), 0.004,
              1e-6);
  EXPECT_TRUE(controller.describe(0).contains("offset 0.004"));
  EXPECT_FALSE(controller.setRelationOffset(2, 0.001));  // parallel: no offset
  EXPECT_TRUE(errors.last().at(0).toString().contains("parallel"));
  EXPECT_FALSE(controller.setRelationOffset(9, 0.001));
  EXPECT_FALSE(controller.setRelationOffset(0, std::numeric_limits<double>::quiet_NaN()));
  EXPECT_EQ(errors.size(), 3);
  ASSERT_TRUE(controller.undo());
  EXPECT_DOUBLE_EQ(controller.relations()[0].offset, 0.0);
}

TEST_F(RelationControllerTest, SaveAndLoadRoundTrip) {
  stateFigure1();
  EXPECT_TRUE(controller.isModified());
  QSignalSpy saved(&controller, &RelationController::taskSaved);
  const QString path = QString::fromStdString(test::tempDir() + "/stated.task.json");
  ASSERT_TRUE(controller.saveTask(path));
  EXPECT_EQ(saved.size(), 1);
  EXPECT_FALSE(controller.isModified());
  EXPECT_EQ(controller.taskPath(), path);

  // The file says the same as the bundled task, for the core reader too.
  const Task written = handey::loadTask(path.toStdString());
  const Task bundled = handey::loadTask(figure1_task.toStdString());
  ASSERT_EQ(written.steps.size(), 1u);
  EXPECT_EQ(taskToJson(written), taskToJson(bundled));
  EXPECT_EQ(taskToJson(controller.toTask()), taskToJson(bundled));

  RelationController other;
  other.setScene(*scene_);
  QSignalSpy loaded(&other, &RelationController::taskLoaded);
  QSignalSpy changed(&other, &RelationController::relationsChanged);
  ASSERT_TRUE(other.loadTask(path));
  EXPECT_EQ(loaded.size(), 1);
  EXPECT_EQ(changed.size(), 1);
  EXPECT_EQ(other.descriptions(), controller.descriptions());
  EXPECT_EQ(other.partA(), "A");
  EXPECT_EQ(other.partB(), "B");
  EXPECT_FALSE(other.canUndo());  // loading is not an edit
  ASSERT_EQ(other.solution().status, StepSolution::Status::Ok);
  EXPECT_TRUE(other.solution().a_world.isApprox(controller.solution().a_world, 1e-12));
}

TEST_F(RelationControllerTest, BadTaskFilesAreErrorsNamingTheFileAndChangeNothing) {
  ASSERT_TRUE(controller.loadTask(figure1_task));
  const QStringList before = controller.descriptions();
  QSignalSpy errors(&controller, &RelationController::errorOccurred);
  QSignalSpy changed(&controller, &RelationController::relationsChanged);

  const auto expectRejected = [&](const std::string& name, const std::string& text,
                                  const char* detail) {
    const std::string path = writeFile(name, text);
    const int count = errors.size();
    EXPECT_FALSE(controller.loadTask(QString::fromStdString(path))) << name;
    ASSERT_EQ(errors.size(), count + 1) << name;
    const QString message = errors.last().at(0).toString();
    EXPECT_TRUE(message.contains(QString::fromStdString(name))) << message.toStdString();
    EXPECT_TRUE(message.contains(detail)) << message.toStdString();
  };
  expectRejected("truncated.task.json", R"({"format": "handey-task/1", "steps": [)", "");
  expectRejected("typo.task.json", R"({"format": "handey-task/1", "stpes": []})", "stpes");
  expectRejected("face20.task.json", R"({"format": "handey-task/1", "steps": [{"place": "A",
      "on": "B", "relations": [{"type": "against", "a": {"face": 20}, "b": {"face": 0}}]}]})",
                 "relations[0].a");
  expectRejected("ghost.task.json", R"({"format": "handey-task/1", "steps": [{"place": "ghost",
      "on": "B", "relations": [{"type": "against", "a": {"face": 0}, "b": {"face": 0}}]}]})",
                 "ghost");
  const QString missing = QString::fromStdString(test::tempDir() + "/absent.task.json");
  EXPECT_FALSE(controller.loadTask(missing));
  EXPECT_TRUE(errors.last().at(0).toString().contains("absent.task.json"));

  EXPECT_EQ(changed.size(), 0);
  EXPECT_EQ(controller.descriptions(), before);
  EXPECT_EQ(controller.solution().status, StepSolution::Status::Ok);
}

TEST_F(RelationControllerTest, SavingRefusesAnIncompleteStepOrAnUnwritablePlace) {
  QSignalSpy errors(&controller, &RelationController::errorOccurred);
  const QString path = QString::fromStdString(test::tempDir() + "/incomplete.task.json");
  EXPECT_FALSE(controller.saveTask(path));  // no step at all
  ASSERT_TRUE(controller.setParts("A", "B"));
  EXPECT_FALSE(controller.saveTask(path));  // no relation
  EXPECT_TRUE(errors.last().at(0).toString().contains("at least one relation"));
  EXPECT_FALSE(std::ifstream(path.toStdString()).good());

  ASSERT_TRUE(controller.addRelationFaces(RelationType::Against, 0, 0));
  const QString nowhere = QString::fromStdString(test::tempDir() + "/no_such_folder/x.task.json");
  EXPECT_FALSE(controller.saveTask(nowhere));
  EXPECT_TRUE(errors.last().at(0).toString().contains("no_such_folder"));
  EXPECT_EQ(errors.size(), 3);
  EXPECT_TRUE(controller.isModified());
}

TEST_F(RelationControllerTest, MultiStepTasksEditTheCurrentStep) {
  const std::string two = writeFile("two.task.json", R"({"format": "handey-task/1", "steps": [
      {"place": "A", "on": "B", "relations": [{"type": "against", "a": {"face": 0}, "b": {"face": 0}}]},
      {"place": "A", "on": "table", "relations": [{"type": "against", "a": {"face": 0}, "b": {"face": 5}}]}]})");
  ASSERT_TRUE(controller.loadTask(QString::fromStdString(two)));
  EXPECT_EQ(controller.stepCount(), 2);
  QSignalSpy errors(&controller, &RelationController::errorOccurred);
  ASSERT_TRUE(controller.setCurrentStep(1));
  EXPECT_EQ(controller.partB(), "table");
  EXPECT_EQ(controller.describe(0), "face 0 of A against face 5 of table");
  ASSERT_TRUE(controller.addRelationFaces(RelationType::Parallel, 9, 0, Sense::Either));
  EXPECT_EQ(controller.task().steps[1].relations.size(), 2u);
  EXPECT_EQ(controller.task().steps[0].relations.size(), 1u);
  EXPECT_FALSE(controller.setCurrentStep(2));
  EXPECT_EQ(errors.size(), 1);
  ASSERT_TRUE(controller.undo());
  EXPECT_EQ(controller.task().steps[1].relations.size(), 1u);
}

}  // namespace
}  // namespace handey
