// TaskPanel bound to its controllers: the relation actions (disabled without picks, adding the
// right relation with picks, the default sense and offset), the part choosers, the picks line,
// editing through the edit row and the context menu, undo / redo following the controller;
// planning Figure 1 with a moving progress bar and a filled stage table, markers that seek,
// step and speed controls, Approve and Execute; a failed plan's rejected candidates listed.

#include "ui/widgets/task_panel.hpp"

#include <gtest/gtest.h>

#include <QAction>
#include <QApplication>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QLabel>
#include <QListWidget>
#include <QMenu>
#include <QProgressBar>
#include <QPushButton>
#include <QSignalSpy>
#include <QSlider>
#include <QTabWidget>
#include <QTableWidget>
#include <QToolButton>
#include <cmath>
#include <memory>
#include <vector>

#include "core/exec/execute.hpp"
#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/relation_actions.hpp"
#include "ui/widgets/timeline_slider.hpp"

namespace handey {
namespace {

// Guards against a hang only; planning Figure 1 takes well under a second.
constexpr int kWaitMs = 120000;

QApplication& app() {
  qRegisterMetaType<handey::ExecutionReport>("handey::ExecutionReport");
  return test::qtApp();
}

QAction* findAction(QMenu* menu, const QString& text) {
  for (QAction* a : menu->actions()) {
    if (a->text() == text) return a;
    if (a->menu()) {
      if (QAction* inner = findAction(a->menu(), text)) return inner;
    }
  }
  return nullptr;
}

// Makes the application before the fixture's widgets.
struct WithApp {
  WithApp() { app(); }
};

class TaskPanelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(workcell.loadScene(QString::fromStdString(test::modelPath(scene_file_))));
    relations.setScene(workcell.scene());
    plans.setWorld(workcell.scene());
  }

  void loadTask(const std::string& task) {
    ASSERT_TRUE(relations.loadTask(QString::fromStdString(test::modelPath(task))));
  }

  bool plan() {
    QSignalSpy planned(&plans, &PlanController::planned);
    panel.planButton().click();
    return planned.wait(kWaitMs) && planned.last().at(0).toBool();
  }

  WithApp with_app_;
  std::string scene_file_ = "scenes/figure1.scene.json";
  WorkcellController workcell;
  RelationController relations;
  PlanController plans;
  TaskPanel panel{workcell, relations, plans};
};

TEST_F(TaskPanelTest, PartChoosersSetThePartsAndFollowTheController) {
  QComboBox& a = panel.partABox();
  QComboBox& b = panel.partBBox();
  EXPECT_EQ(a.findData("A") >= 0, true);
  EXPECT_LT(a.findData("table"), 0);      // only parts can be placed
  EXPECT_GE(b.findData("table"), 0);      // but anything modelled can carry them
  EXPECT_LT(b.findData("clutter_1"), 0);  // clutter is unknown to the planner
  a.setCurrentIndex(a.findData("A"));
  emit a.activated(a.currentIndex());
  EXPECT_TRUE(relations.partA().isEmpty());  // B not chosen yet
  b.setCurrentIndex(b.findData("B"));
  emit b.activated(b.currentIndex());
  EXPECT_EQ(relations.partA(), "A");
  EXPECT_EQ(relations.partB(), "B");
  // An impossible choice (A on itself) is refused and the choosers go back.
  b.setCurrentIndex(b.findData("A"));
  emit b.activated(b.currentIndex());
  EXPECT_EQ(relations.partB(), "B");
  EXPECT_EQ(b.currentData().toString(), "B");
  // And they follow the controller (undo of the choice).
  ASSERT_TRUE(relations.undo());
  EXPECT_EQ(a.currentData().toString(), "");
}

TEST_F(TaskPanelTest, RelationActionsNeedBothPicksAndAddTheRelationWithTheDefaults) {
  RelationActions& actions = panel.actions();
  ASSERT_TRUE(relations.setParts("A", "B"));
  EXPECT_FALSE(actions.against()->isEnabled());
  EXPECT_FALSE(actions.parallel()->isEnabled());
  EXPECT_FALSE(actions.coplanar()->isEnabled());
  EXPECT_TRUE(actions.against()->toolTip().contains("pick a face"));
  EXPECT_EQ(panel.picksLabel().text(), QString::fromUtf8("A: \u2014 \u00b7 B: \u2014"));

  ASSERT_TRUE(relations.setPickedFace("A", 3));
  EXPECT_EQ(panel.picksLabel().text(), QString::fromUtf8("A: face 3 \u00b7 B: \u2014"));
  EXPECT_FALSE(actions.against()->isEnabled());  // one pick is not enough
  EXPECT_TRUE(panel.clearPicksButton().isEnabled());
  ASSERT_TRUE(relations.setPickedFace("B", 1));
  EXPECT_TRUE(actions.against()->isEnabled());
  EXPECT_TRUE(actions.coplanar()->isEnabled());
  panel.defaultOffsetBox().setValue(2.0);  // mm
  actions.against()->trigger();
  ASSERT_EQ(relations.relationCount(), 1);
  EXPECT_EQ(relations.relations()[0].type, RelationType::Against);
  EXPECT_EQ(*relations.relations()[0].a.face, 3);
  EXPECT_EQ(*relations.relations()[0].b.face, 1);
  EXPECT_NEAR(relations.relations()[0].offset, 0.002, 1e-12);
  EXPECT_FALSE(actions.against()->isEnabled());  // the picks were used
  ASSERT_EQ(panel.relationList().count(), 1);
  EXPECT_TRUE(panel.relationList().item(0)->text().contains("face 3 of A against face 1 of B"))
      << panel.relationList().item(0)->text().toStdString();

  ASSERT_TRUE(relations.setPickedFace("A", 5));
  ASSERT_TRUE(relations.setPickedFace("B", 2));
  QComboBox& sense = panel.defaultSenseBox();
  sense.setCurrentIndex(sense.findData(static_cast<int>(Sense::Opposite)));
  actions.parallel()->trigger();
  ASSERT_EQ(relations.relationCount(), 2);
  EXPECT_EQ(relations.relations()[1].type, RelationType::Parallel);
  EXPECT_EQ(relations.relations()[1].sense, Sense::Opposite);

  ASSERT_TRUE(relations.setPickedFace("A", 0));
  ASSERT_TRUE(relations.setPickedFace("B", 0));
  actions.coplanar()->trigger();
  ASSERT_EQ(relations.relationCount(), 3);
  EXPECT_EQ(relations.relations()[2].type, RelationType::Coplanar);

  // Clear forgets the picks.
  ASSERT_TRUE(relations.setPickedFace("A", 1));
  panel.clearPicksButton().click();
  EXPECT_FALSE(relations.pickedFaceA().has_value());
  EXPECT_FALSE(panel.clearPicksButton().isEnabled());
}

TEST_F(TaskPanelTest, UndoRedoAndDeleteFollowTheController) {
  RelationActions& actions = panel.actions();
  EXPECT_FALSE(actions.undo()->isEnabled());
  EXPECT_FALSE(actions.redo()->isEnabled());
  EXPECT_FALSE(actions.remove()->isEnabled());
  ASSERT_TRUE(relations.setParts("A", "B"));
  ASSERT_TRUE(relations.addRelationFaces(RelationType::Against, 0, 0));
  ASSERT_TRUE(relations.addRelationFaces(RelationType::Against, 8, 1));
  EXPECT_TRUE(actions.undo()->isEnabled());
  EXPECT_TRUE(actions.undo()->text().contains(relations.undoText()));
  EXPECT_TRUE(actions.undo()->text().contains("face 8 of A"));
  EXPECT_EQ(actions.undo()->shortcut(), QKeySequence(QKeySequence::Undo));
  actions.undo()->trigger();
  EXPECT_EQ(relations.relationCount(), 1);
  EXPECT_EQ(panel.relationList().count(), 1);
  ASSERT_TRUE(actions.redo()->isEnabled());
  EXPECT_TRUE(actions.redo()->text().contains("face 8 of A"));
  actions.redo()->trigger();
  EXPECT_EQ(relations.relationCount(), 2);
  EXPECT_FALSE(actions.redo()->isEnabled());

  // Delete acts on the selected relation.
  EXPECT_FALSE(actions.remove()->isEnabled());
  panel.relationList().setCurrentRow(0);
  ASSERT_TRUE(actions.remove()->isEnabled());
  actions.remove()->trigger();
  ASSERT_EQ(relations.relationCount(), 1);
  EXPECT_EQ(*relations.relations()[0].a.face, 8);
}

TEST_F(TaskPanelTest, TheEditRowAndTheContextMenuChangeTypeSenseAndOffset) {
  loadTask("tasks/figure1.task.json");
  ASSERT_EQ(panel.relationList().count(), 4);
  EXPECT_FALSE(panel.editTypeBox().isEnabled());  // nothing selected
  panel.relationList().setCurrentRow(2);          // parallel, same sense
  ASSERT_TRUE(panel.editTypeBox().isEnabled());
  EXPECT_EQ(panel.editTypeBox().currentData().toInt(), static_cast<int>(RelationType::Parallel));
  EXPECT_EQ(panel.editSenseBox().currentData().toInt(), static_cast<int>(Sense::Same));
  EXPECT_TRUE(panel.editSenseBox().isEnabled());
  EXPECT_FALSE(panel.editOffsetBox().isEnabled());  // parallel relations have no offset

  // The context menu: sense, then type.
  std::unique_ptr<QMenu> menu(panel.relationMenu(2));
  QAction* opposite = findAction(menu.get(), "opposite");
  ASSERT_NE(opposite, nullptr);
  opposite->trigger();
  EXPECT_EQ(relations.relations()[2].sense, Sense::Opposite);
  menu.reset(panel.relationMenu(0));
  QAction* coplanar = findAction(menu.get(), "coplanar");
  ASSERT_NE(coplanar, nullptr);
  coplanar->trigger();
  EXPECT_EQ(relations.relations()[0].type, RelationType::Coplanar);
  EXPECT_TRUE(panel.relationList().item(0)->text().contains("coplanar"));
  ASSERT_TRUE(relations.undo());  // back to against, so the task still solves

  // The edit row: an offset in mm becomes metres in the relation, one undo entry.
  panel.relationList().setCurrentRow(1);
  ASSERT_TRUE(panel.editOffsetBox().isEnabled());
  panel.editOffsetBox().setValue(1.5);
  emit panel.editOffsetBox().editingFinished();
  EXPECT_NEAR(relations.relations()[1].offset, 0.0015, 1e-12);
  EXPECT_TRUE(relations.undoText().contains("edit relation 2"));
  EXPECT_TRUE(panel.relationList().item(1)->text().contains("offset"));
  // Type through the edit row.
  QComboBox& type = panel.editTypeBox();
  type.setCurrentIndex(type.findData(static_cast<int>(RelationType::Parallel)));
  emit type.activated(type.currentIndex());
  EXPECT_EQ(relations.relations()[1].type, RelationType::Parallel);
  EXPECT_TRUE(panel.editSenseBox().isEnabled());

  // Delete from the context menu.
  menu.reset(panel.relationMenu(3));
  QAction* remove = findAction(menu.get(), "Delete");
  ASSERT_NE(remove, nullptr);
  remove->trigger();
  EXPECT_EQ(relations.relationCount(), 3);
}

TEST_F(TaskPanelTest, PlanningMovesTheProgressBarAndFillsTheStageTable) {
  loadTask("tasks/figure1.task.json");
  std::vector<int> progress;
  // Connected after the panel's own slot: sees the bar as the panel left it.
  QObject::connect(&plans, &PlanController::stageStarted, &panel,
                   [&] { progress.push_back(panel.progressBar().value()); });
  EXPECT_FALSE(panel.cancelButton().isEnabled());
  QSignalSpy planned(&plans, &PlanController::planned);
  panel.planButton().click();
  EXPECT_TRUE(panel.cancelButton().isEnabled());
  EXPECT_FALSE(panel.planButton().isEnabled());
  ASSERT_TRUE(planned.wait(kWaitMs));
  ASSERT_TRUE(planned.last().at(0).toBool());

  ASSERT_GE(progress.size(), 6u);
  for (std::size_t i = 1; i < progress.size(); ++i) EXPECT_GT(progress[i], progress[i - 1]);
  EXPECT_GT(progress.front(), 0);
  EXPECT_LT(progress.back(), panel.progressBar().maximum());
  EXPECT_EQ(panel.progressBar().value(), panel.progressBar().maximum());

  QTableWidget& table = panel.stageTable();
  ASSERT_EQ(table.rowCount(), static_cast<int>(plans.stagesSeen().size()) + 1);  // + total
  const QStringList expected{"relations", "sense",  "locate",  "occupancy",
                             "grasps",    "motion", "validate"};
  double sum = 0.0;
  for (int row = 0; row < expected.size(); ++row) {
    EXPECT_EQ(table.item(row, 0)->text(), expected[row]);
    EXPECT_EQ(table.item(row, 1)->text(), "1");
    bool number = false;
    const double ms = table.item(row, 2)->text().toDouble(&number);
    EXPECT_TRUE(number) << table.item(row, 2)->text().toStdString();
    EXPECT_GE(ms, 0.0);
    sum += ms;
    EXPECT_EQ(table.item(row, 3)->text(), "ok");
  }
  EXPECT_EQ(table.item(expected.size(), 0)->text(), "total");
  const double total = table.item(expected.size(), 2)->text().toDouble();
  EXPECT_GT(total, 0.0);
  EXPECT_LE(sum, total + 0.5);  // the stages run within the planning (0.1 ms rounding each)
  // The interpreter's own time per stage is on the time cell.
  EXPECT_TRUE(table.item(4, 2)->toolTip().contains("interpreter")) << "motion";
  EXPECT_FALSE(panel.cancelButton().isEnabled());
  EXPECT_EQ(panel.rejectedList().count(), static_cast<int>(plans.rejectedText().size()));
}

TEST_F(TaskPanelTest, MarkersStepAndSpeedControlsDriveThePlayback) {
  loadTask("tasks/figure1.task.json");
  ASSERT_TRUE(plan());
  ASSERT_EQ(panel.markerList().count(), static_cast<int>(plans.markers().size()));
  ASSERT_GE(panel.markerList().count(), 2);  // grasp, placement
  EXPECT_TRUE(panel.markerList().item(0)->text().contains("grasp A"));
  // The timeline carries a tick per marker.
  auto* timeline = dynamic_cast<TimelineSlider*>(&panel.timeline());
  ASSERT_NE(timeline, nullptr);
  ASSERT_EQ(timeline->ticks().size(), plans.markers().size());
  EXPECT_EQ(timeline->ticks().back().value,
            static_cast<int>(std::lround(1000 * plans.markers().back().time / plans.duration())));
  // A click on a marker puts the playhead there (and the arm in the workcell follows).
  const int last = panel.markerList().count() - 1;
  emit panel.markerList().itemClicked(panel.markerList().item(last));
  EXPECT_NEAR(plans.currentTime(), plans.markers().back().time, 1e-9);
  EXPECT_TRUE(panel.timeLabel().text().contains(QString::number(plans.duration(), 'f', 2)));
  // The operation under way there: the release, or the move that starts at the same instant.
  EXPECT_GE(plans.frame().op, plans.markers().back().op);
  EXPECT_EQ(panel.operationLabel().text(), "Operation " + plans.operationText(plans.frame().op));

  // Step buttons: to the next / previous operation boundary.
  plans.seek(0.0);
  panel.stepForwardButton().click();
  const double after_step = plans.currentTime();
  EXPECT_GT(after_step, 0.0);
  panel.stepForwardButton().click();
  EXPECT_GT(plans.currentTime(), after_step);
  panel.stepBackButton().click();
  EXPECT_NEAR(plans.currentTime(), after_step, 1e-9);
  EXPECT_TRUE(panel.operationLabel().text().contains("move"))
      << panel.operationLabel().text().toStdString();

  // Speed: the combo sets the controller's factor.
  QComboBox& speed = panel.speedBox();
  EXPECT_DOUBLE_EQ(plans.speed(), 1.0);
  speed.setCurrentIndex(speed.findData(10.0));
  EXPECT_DOUBLE_EQ(plans.speed(), 10.0);
  speed.setCurrentIndex(speed.findData(0.25));
  EXPECT_DOUBLE_EQ(plans.speed(), 0.25);

  // Play, then pause, through the one button.
  panel.playButton().click();
  EXPECT_TRUE(plans.isPlaying());
  panel.playButton().click();
  EXPECT_FALSE(plans.isPlaying());
}

TEST_F(TaskPanelTest, ScrubsApprovesAndExecutesWithTheBlockerShownUntilApproved) {
  EXPECT_FALSE(panel.planButton().isEnabled());  // nothing stated yet
  loadTask("tasks/figure1.task.json");
  ASSERT_EQ(panel.relationList().count(), 4);
  EXPECT_TRUE(panel.relationList().item(0)->text().contains("against"));
  EXPECT_FALSE(panel.solveLabel().text().isEmpty());
  ASSERT_TRUE(panel.planButton().isEnabled());
  EXPECT_FALSE(panel.executeButton().isEnabled());
  EXPECT_TRUE(panel.executeButton().toolTip().contains("no plan"));

  ASSERT_TRUE(plan());
  EXPECT_TRUE(panel.planLabel().text().contains("s of motion"));
  // Scrubbing moves the arm of the workcell (the 3-D view follows it).
  const Eigen::VectorXd home = workcell.configuration();
  panel.timeline().setValue(500);
  EXPECT_GT((workcell.configuration() - home).norm(), 0.01);
  EXPECT_NEAR(plans.currentTime(), 0.5 * plans.duration(), plans.duration() / 999.0);

  EXPECT_FALSE(panel.executeButton().isEnabled());  // not approved
  EXPECT_TRUE(panel.executeButton().toolTip().contains("not approved"))
      << panel.executeButton().toolTip().toStdString();
  EXPECT_TRUE(panel.executeBlockerLabel().text().contains("not approved"));
  ASSERT_TRUE(panel.approveButton().isEnabled());
  panel.approveButton().click();
  EXPECT_FALSE(panel.approveButton().isEnabled());
  ASSERT_TRUE(panel.executeButton().isEnabled());
  EXPECT_TRUE(panel.executeBlockerLabel().text().contains("Ready"));
  QSignalSpy executed(&plans, &PlanController::executed);
  panel.executeButton().click();
  ASSERT_TRUE(executed.wait(kWaitMs));
  EXPECT_TRUE(panel.planLabel().text().contains("completed"))
      << panel.planLabel().text().toStdString();
  EXPECT_FALSE(panel.executeButton().isEnabled());  // executed once
  EXPECT_TRUE(panel.executeButton().toolTip().contains("executed already"));
}

class FailedPlanTest : public TaskPanelTest {
 protected:
  FailedPlanTest() { scene_file_ = "scenes/regrasp.scene.json"; }
};

TEST_F(FailedPlanTest, AFailedPlanShowsTheStageTheReasonAndEveryRejectedCandidate) {
  loadTask("tasks/regrasp_block_3.task.json");
  EXPECT_FALSE(plan());
  ASSERT_TRUE(plans.hasPlan());
  ASSERT_EQ(plans.plan().status, Plan::Status::Failed);
  const QStringList rejected = plans.rejectedText();
  ASSERT_FALSE(rejected.isEmpty());
  ASSERT_EQ(panel.rejectedList().count(), rejected.size());
  EXPECT_EQ(panel.rejectedList().item(0)->text(), rejected.front());
  EXPECT_TRUE(panel.rejectedList().item(0)->text().contains(":"));
  EXPECT_TRUE(panel.failureLabel().text().contains("regrasp"))
      << panel.failureLabel().text().toStdString();
  EXPECT_TRUE(panel.failureLabel().text().contains(
      QString::fromStdString(plans.plan().failure_reason).toHtmlEscaped().left(20)));
  EXPECT_EQ(panel.planTabs().currentIndex(), 2);  // the rejected list is brought forward
  EXPECT_TRUE(panel.planTabs().tabText(2).contains(QString::number(rejected.size())));
  // The stage table ends with the failed stage.
  QTableWidget& table = panel.stageTable();
  const int last = static_cast<int>(plans.stagesSeen().size()) - 1;
  ASSERT_GE(last, 0);
  EXPECT_EQ(table.item(last, 0)->text(), "regrasp");
  EXPECT_EQ(table.item(last, 3)->text(), "failed");
  EXPECT_TRUE(panel.progressBar().format().contains("regrasp"));
  EXPECT_FALSE(panel.approveButton().isEnabled());
  EXPECT_FALSE(panel.executeButton().isEnabled());
  EXPECT_TRUE(panel.executeBlockerLabel().text().contains("failed at regrasp"));
}

}  // namespace
}  // namespace handey
