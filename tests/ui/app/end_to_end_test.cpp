// The scripted end-to-end session: the main window loads the bundled
// workcell, the operator states the Figure-2 relations by clicks in the 3-D view (a left click
// on a face of A, a right click on a face of B, the relation chosen in the menu that pops up),
// plans, approves and executes on the simulated robot, and A ends at its final place. Needs
// an X display (the suite runs it under xvfb-run); skips without one.

#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>
#include <vtkCamera.h>
#include <vtkRenderer.h>

#include <QApplication>
#include <QComboBox>
#include <QMenu>
#include <QMouseEvent>
#include <QPushButton>
#include <QSettings>
#include <QSurfaceFormat>
#include <QTest>
#include <algorithm>
#include <cstdlib>

#include "core/task/solve_step.hpp"
#include "core/task/task.hpp"
#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/message_log.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/main_window.hpp"
#include "ui/widgets/relation_actions.hpp"
#include "ui/widgets/task_panel.hpp"
#include "ui/widgets/workcell_view.hpp"

namespace handey {
namespace {

class EndToEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::getenv("DISPLAY") || !*std::getenv("DISPLAY")) {
      GTEST_SKIP() << "no X display (DISPLAY unset): run under xvfb-run";
    }
    test::qtApp(QVTKOpenGLNativeWidget::defaultFormat());
    QCoreApplication::setOrganizationName("handey-tests");
    QCoreApplication::setApplicationName("handey_test_ui_end_to_end");
    window_ = std::make_unique<MainWindow>(workcell_, log_, MainWindow::Options{false});
    window_->resize(1280, 860);
    window_->show();
    ASSERT_TRUE(QTest::qWaitForWindowExposed(window_.get()));
    ASSERT_TRUE(
        workcell_.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
    QApplication::processEvents();
  }

  WorkcellView& view() { return window_->view(); }

  void send(QWidget* to, QEvent::Type type, QPoint at, Qt::MouseButton button,
            Qt::MouseButtons buttons) {
    QMouseEvent event(type, at, to->mapToGlobal(at), button, buttons, Qt::NoModifier);
    QApplication::sendEvent(to, &event);
  }

  // Turns the camera to look at the face from in front of it (as an operator orbits to it)
  // and returns the widget position of a point of it (its centroid, or for a face whose
  // centroid is off the face, like a U-shaped one, the centre of one of its big triangles)
  // where a pick names that very face.
  std::optional<QPoint> aimAt(const std::string& body, int face) {
    const Body& b = workcell_.scene().body(body);
    const Face& f = b.geometry->faces()[static_cast<std::size_t>(face)];
    const Eigen::Vector3d normal = b.pose.linear() * f.normal;
    std::vector<Eigen::Vector3d> points = {b.pose * f.centroid};
    std::vector<std::pair<double, Eigen::Vector3d>> triangles;
    for (const int t : f.triangles) {
      const auto& tri = b.geometry->triangles()[static_cast<std::size_t>(t)];
      const auto& v = b.geometry->vertices();
      const Eigen::Vector3d p0 = v[tri[0]], p1 = v[tri[1]], p2 = v[tri[2]];
      triangles.emplace_back(-(p1 - p0).cross(p2 - p0).norm(), b.pose * ((p0 + p1 + p2) / 3.0));
    }
    std::sort(triangles.begin(), triangles.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    for (std::size_t k = 0; k < triangles.size() && k < 3; ++k)
      points.push_back(triangles[k].second);
    vtkCamera* camera = view().sceneRenderer().renderer()->GetActiveCamera();
    Eigen::Vector3d side = normal.cross(Eigen::Vector3d::UnitZ());
    if (side.norm() < 1e-6) side = Eigen::Vector3d::UnitX();
    side.normalize();
    // From in front of the face, a little to the side, then more and more from above (a wall
    // inside a channel is seen over the opposite wall).
    std::vector<Eigen::Vector3d> directions;
    for (const double above : {0.0, 1.0, 2.5, 5.0}) {
      for (const double tilt : {0.35, 0.0, -0.35}) {
        const Eigen::Vector3d d =
            (normal + tilt * side + above * Eigen::Vector3d::UnitZ()).normalized();
        if (d.dot(normal) > 0.1) directions.push_back(d);
      }
    }
    for (const Eigen::Vector3d& centroid : points) {
      for (const Eigen::Vector3d& direction : directions) {
        const Eigen::Vector3d eye = centroid + 0.6 * direction;
        const Eigen::Vector3d up =
            std::abs(direction.z()) > 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
        camera->SetFocalPoint(centroid.data());
        camera->SetPosition(eye.data());
        camera->SetViewUp(up.data());
        view().refresh();
        QApplication::processEvents();
        const QPoint at = view().widgetPosition(centroid);
        const std::optional<PickHit> hit = view().pickAt(at);
        if (hit && hit->info.name == body && hit->face == face) return at;
      }
    }
    return std::nullopt;
  }

  WorkcellController workcell_;
  MessageLog log_;
  std::unique_ptr<MainWindow> window_;
};

TEST_F(EndToEnd, StatesTheFigure2RelationsByClicksPlansApprovesExecutesAndAEndsAtItsPlace) {
  const Task task = loadTask(test::modelPath("tasks/figure1.task.json"));
  ASSERT_EQ(task.steps.size(), 1u);
  const TaskStep& step = task.steps[0];
  const SolveReport truth = solveStep(workcell_.scene(), task, 0);
  ASSERT_EQ(truth.status, SolveReport::Status::Ok);

  // The parts, as the operator chooses them in the task panel.
  TaskPanel& panel = window_->taskPanel();
  for (auto [box, name] : {std::pair{&panel.partABox(), "A"}, std::pair{&panel.partBBox(), "B"}}) {
    const int index = box->findData(QString(name));
    ASSERT_GE(index, 0) << name;
    box->setCurrentIndex(index);
    emit box->activated(index);  // what choosing it with the mouse does
  }
  RelationController& relations = window_->relations();
  ASSERT_EQ(relations.partA(), "A");
  ASSERT_EQ(relations.partB(), "B");

  for (std::size_t k = 0; k < step.relations.size(); ++k) {
    const Relation& r = step.relations[k];
    const int face_a = truth.face_a[k];
    const int face_b = truth.face_b[k];
    SCOPED_TRACE("relation " + std::to_string(k));
    if (r.type == RelationType::Parallel) {
      QComboBox& sense = panel.defaultSenseBox();
      sense.setCurrentIndex(sense.findData(static_cast<int>(r.sense)));
    }
    // A left click on A's face picks it.
    const auto at_a = aimAt("A", face_a);
    ASSERT_TRUE(at_a) << "face " << face_a << " of A cannot be pointed at";
    send(&view(), QEvent::MouseButtonPress, *at_a, Qt::LeftButton, Qt::LeftButton);
    send(&view(), QEvent::MouseButtonRelease, *at_a, Qt::LeftButton, Qt::NoButton);
    ASSERT_EQ(relations.pickedFaceA(), face_a);
    // A right click on B's face picks it and pops up the relation menu; the operator clicks
    // the relation in it.
    const auto at_b = aimAt("B", face_b);
    ASSERT_TRUE(at_b) << "face " << face_b << " of B cannot be pointed at";
    send(&view(), QEvent::MouseButtonPress, *at_b, Qt::RightButton, Qt::RightButton);
    send(&view(), QEvent::MouseButtonRelease, *at_b, Qt::RightButton, Qt::NoButton);
    ASSERT_EQ(relations.pickedFaceB(), face_b);
    QMenu* menu = window_->relationMenu();
    ASSERT_TRUE(QTest::qWaitFor([&] { return menu->isVisible(); }, 3000));
    RelationActions& actions = panel.actions();
    QAction* choice = r.type == RelationType::Against    ? actions.against()
                      : r.type == RelationType::Parallel ? actions.parallel()
                                                         : actions.coplanar();
    ASSERT_TRUE(choice->isEnabled());
    const QRect item = menu->actionGeometry(choice);
    ASSERT_TRUE(item.isValid()) << "the menu does not hold " << choice->text().toStdString();
    QTest::mouseClick(menu, Qt::LeftButton, Qt::NoModifier, item.center());
    ASSERT_TRUE(QTest::qWaitFor([&] { return !menu->isVisible(); }, 3000));
    ASSERT_EQ(relations.relationCount(), static_cast<int>(k + 1));
    const Relation& added = relations.relations().back();
    EXPECT_EQ(added.type, r.type);
    if (r.type == RelationType::Parallel) {
      EXPECT_EQ(added.sense, r.sense);
    }
    EXPECT_FALSE(relations.pickedFaceA().has_value()) << "the picks are used up";
  }
  // The solver's verdict: A fully placed, where the task file puts it; the ghost is shown.
  const StepSolution& solution = relations.solution();
  ASSERT_EQ(solution.status, StepSolution::Status::Ok) << solution.reason.toStdString();
  EXPECT_LT((solution.a_world.translation() - truth.pose_world.translation()).norm(), 1e-6);
  EXPECT_NE(view().sceneRenderer().ghostActor("goal"), nullptr);

  // Plan, approve, execute.
  PlanController& plans = window_->plans();
  ASSERT_TRUE(panel.planButton().isEnabled());
  QTest::mouseClick(&panel.planButton(), Qt::LeftButton);
  ASSERT_TRUE(
      QTest::qWaitFor([&] { return plans.state() == PlanController::State::Planned; }, 120000))
      << "state " << static_cast<int>(plans.state());
  ASSERT_TRUE(plans.hasPlan());
  ASSERT_EQ(plans.plan().status, Plan::Status::Ok) << plans.plan().failure_reason;
  EXPECT_FALSE(panel.executeButton().isEnabled()) << "not before the approval";
  QTest::mouseClick(&panel.approveButton(), Qt::LeftButton);
  ASSERT_TRUE(plans.isApproved());
  ASSERT_TRUE(panel.executeButton().isEnabled());
  QTest::mouseClick(&panel.executeButton(), Qt::LeftButton);
  ASSERT_TRUE(
      QTest::qWaitFor([&] { return plans.state() == PlanController::State::Executed; }, 120000));
  ASSERT_TRUE(plans.lastExecution().has_value());
  EXPECT_EQ(plans.lastExecution()->status, ExecutionReport::Status::Completed)
      << plans.lastExecution()->reason;
  // A is at its final place in the operator's world and in the 3-D view.
  ASSERT_NE(plans.world(), nullptr);
  const Pose& a = plans.world()->body("A").pose;
  EXPECT_LT((a.translation() - truth.pose_world.translation()).norm(), 5e-4);
  EXPECT_LT(Eigen::AngleAxisd(a.rotation().transpose() * truth.pose_world.rotation()).angle(),
            0.05 * M_PI / 180.0);
  const std::optional<Pose> shown = view().sceneRenderer().bodyPose("A");
  ASSERT_TRUE(shown.has_value());
  EXPECT_LT((shown->translation() - truth.pose_world.translation()).norm(), 5e-4);
}

}  // namespace
}  // namespace handey
