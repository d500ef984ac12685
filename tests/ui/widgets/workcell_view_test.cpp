// WorkcellView's interaction: hover highlights the face under the
// cursor, a click without drag picks it, a drag still orbits, a right click asks for the
// relation menu; the relations' solution appears as a ghost, arrows or red faces; the plan's
// playback moves the arm and the held part; plan markers and the located pose are drawn.
// Needs an X display with OpenGL (the suite runs it under xvfb-run); skips without one.

#include "ui/widgets/workcell_view.hpp"

#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>
#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkMatrix4x4.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>

#include <QApplication>
#include <QMouseEvent>
#include <QSignalSpy>
#include <QSurfaceFormat>
#include <QTest>
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "core/robot/gripper.hpp"
#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

Pose poseOf(vtkMatrix4x4* m) {
  Pose pose = Pose::Identity();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) pose.matrix()(r, c) = m->GetElement(r, c);
  }
  return pose;
}

double poseError(const Pose& a, const Pose& b) { return (a.matrix() - b.matrix()).norm(); }

// World box of a polyhedron's local bounding box at a pose: what vtkProp3D::GetBounds gives.
Eigen::AlignedBox3d boxAt(const Polyhedron& poly, const Pose& pose) {
  Eigen::AlignedBox3d box;
  for (int i = 0; i < 8; ++i) {
    box.extend(pose * poly.bounds().corner(static_cast<Eigen::AlignedBox3d::CornerType>(i)));
  }
  return box;
}

Eigen::AlignedBox3d boundsOf(vtkActor* actor) {
  double b[6];
  actor->GetBounds(b);
  return {Eigen::Vector3d(b[0], b[2], b[4]), Eigen::Vector3d(b[1], b[3], b[5])};
}

class WorkcellViewTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::getenv("DISPLAY") || !*std::getenv("DISPLAY")) {
      GTEST_SKIP() << "no X display (DISPLAY unset): run under xvfb-run";
    }
    test::qtApp(QVTKOpenGLNativeWidget::defaultFormat());
    ASSERT_TRUE(
        workcell_.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
    view_ = std::make_unique<WorkcellView>();
    view_->resize(640, 480);
    view_->show();
    ASSERT_TRUE(QTest::qWaitForWindowExposed(view_.get()));
    view_->showWorkcell(workcell_);
    QApplication::processEvents();
  }

  SceneRenderer& scene() { return view_->sceneRenderer(); }

  void send(QEvent::Type type, QPoint at, Qt::MouseButton button, Qt::MouseButtons buttons) {
    QMouseEvent event(type, at, view_->mapToGlobal(at), button, buttons, Qt::NoModifier);
    QApplication::sendEvent(view_.get(), &event);
  }
  void moveTo(QPoint at) { send(QEvent::MouseMove, at, Qt::NoButton, Qt::NoButton); }
  void click(QPoint at, Qt::MouseButton button) {
    send(QEvent::MouseButtonPress, at, button, button);
    send(QEvent::MouseButtonRelease, at, button, Qt::NoButton);
  }

  // A face of `body` whose projected centroid shows that very face (faces turned towards the
  // camera first), and the widget position of that centroid.
  std::pair<int, QPoint> visibleFace(const std::string& body) {
    const Body& b = workcell_.scene().body(body);
    const Eigen::Vector3d eye =
        Eigen::Map<const Eigen::Vector3d>(scene().renderer()->GetActiveCamera()->GetPosition());
    std::vector<std::pair<double, int>> order;
    for (const Face& face : b.geometry->faces()) {
      const Eigen::Vector3d centroid = b.pose * face.centroid;
      const double facing = (b.pose.linear() * face.normal).dot((eye - centroid).normalized());
      if (facing > 0.2) order.emplace_back(-facing * std::sqrt(face.area), face.index);
    }
    std::sort(order.begin(), order.end());
    for (const auto& [score, index] : order) {
      const QPoint at = view_->widgetPosition(b.pose * b.geometry->faces()[index].centroid);
      const std::optional<PickHit> hit = view_->pickAt(at);
      if (hit && hit->info.name == body && hit->face == index) return {index, at};
    }
    return {-1, QPoint()};
  }

  // A widget position over the background (no body there).
  QPoint background() {
    for (const QPoint& p : {QPoint(6, 6), QPoint(633, 6), QPoint(6, 473), QPoint(633, 473)}) {
      if (!scene().pick(p.x(), 479 - p.y())) return p;
    }
    return QPoint(-1, -1);
  }

  Eigen::Vector3d viewDirection() {
    vtkCamera* camera = scene().renderer()->GetActiveCamera();
    return Eigen::Map<const Eigen::Vector3d>(camera->GetDirectionOfProjection()).normalized();
  }

  WorkcellController workcell_;
  std::unique_ptr<WorkcellView> view_;
};

TEST_F(WorkcellViewTest, HoverHighlightsTheFaceUnderTheCursorAndBackgroundClearsIt) {
  const auto [face, at] = visibleFace("A");
  ASSERT_GE(face, 0) << "no face of A visible at its centroid in the Home view";
  QSignalSpy hovered(view_.get(), &WorkcellView::faceHovered);
  moveTo(at);
  ASSERT_EQ(hovered.count(), 1);  // the first move after a while is picked at once
  EXPECT_EQ(hovered.last().at(0).toString(), "A");
  EXPECT_EQ(hovered.last().at(1).toInt(), face);
  ASSERT_TRUE(scene().hoveredFace().has_value());
  EXPECT_EQ(*scene().hoveredFace(), SceneRenderer::FaceRef("A", face));
  const std::vector<vtkActor*> overlay = scene().faceOverlayActors("hover");
  ASSERT_EQ(overlay.size(), 1u);
  EXPECT_TRUE(overlay[0]->GetVisibility());
  EXPECT_FALSE(overlay[0]->GetPickable());
  // The highlight sits on A: its bounds are inside A's, lifted a hair.
  const Body& a = workcell_.scene().body("A");
  Eigen::AlignedBox3d a_box = boxAt(*a.geometry, a.pose);
  a_box.extend(a_box.min() - Eigen::Vector3d::Constant(0.002));
  a_box.extend(a_box.max() + Eigen::Vector3d::Constant(0.002));
  EXPECT_TRUE(a_box.contains(boundsOf(overlay[0])));

  // The same face again: no new signal.
  moveTo(at + QPoint(1, 0));
  QTest::qWait(WorkcellView::kHoverIntervalMs + 20);
  EXPECT_EQ(hovered.count(), 1);

  const QPoint empty = background();
  ASSERT_GE(empty.x(), 0) << "no background pixel in the corners";
  ASSERT_FALSE(view_->pickAt(empty).has_value());
  moveTo(empty);
  if (hovered.count() < 2) {
    ASSERT_TRUE(hovered.wait(1000));  // throttled: picked a bit later
  }
  EXPECT_EQ(hovered.last().at(0).toString(), "");
  EXPECT_EQ(hovered.last().at(1).toInt(), -1);
  EXPECT_FALSE(scene().hoveredFace().has_value());
  EXPECT_TRUE(scene().faceOverlayActors("hover").empty());
}

TEST_F(WorkcellViewTest, AClickPicksAFaceOfBAndADragOrbitsWithoutPicking) {
  const auto [face, at] = visibleFace("B");
  ASSERT_GE(face, 0) << "no face of B visible at its centroid in the Home view";
  QSignalSpy picked(view_.get(), &WorkcellView::facePicked);
  QSignalSpy menu(view_.get(), &WorkcellView::faceContextMenuRequested);
  click(at, Qt::LeftButton);
  ASSERT_EQ(picked.count(), 1);
  EXPECT_EQ(picked.last().at(0).toString(), "B");
  EXPECT_EQ(picked.last().at(1).toInt(), face);
  EXPECT_EQ(menu.count(), 0);

  // Press, drag 40 px and back, release where the press was: the camera orbits while the
  // mouse moves, and the release over B's face picks nothing because the mouse was dragged.
  const Eigen::Vector3d before = viewDirection();
  send(QEvent::MouseButtonPress, at, Qt::LeftButton, Qt::LeftButton);
  for (int step = 1; step <= 4; ++step) {
    send(QEvent::MouseMove, at + QPoint(10 * step, 0), Qt::NoButton, Qt::LeftButton);
  }
  const Eigen::Vector3d during = viewDirection();
  EXPECT_GT(std::acos(std::clamp(before.dot(during), -1.0, 1.0)), 0.05)
      << "before " << before.transpose() << " during " << during.transpose();
  for (int step = 3; step >= 0; --step) {
    send(QEvent::MouseMove, at + QPoint(10 * step, 0), Qt::NoButton, Qt::LeftButton);
  }
  const std::optional<PickHit> under = view_->pickAt(at);
  ASSERT_TRUE(under.has_value());
  EXPECT_EQ(under->info.name, "B");
  send(QEvent::MouseButtonRelease, at, Qt::LeftButton, Qt::NoButton);
  QApplication::processEvents();
  EXPECT_EQ(picked.count(), 1);
}

TEST_F(WorkcellViewTest, ARightClickOnAFaceAsksForTheRelationMenu) {
  const auto [face, at] = visibleFace("A");
  ASSERT_GE(face, 0);
  QSignalSpy picked(view_.get(), &WorkcellView::facePicked);
  QSignalSpy menu(view_.get(), &WorkcellView::faceContextMenuRequested);
  click(at, Qt::RightButton);
  ASSERT_EQ(menu.count(), 1);
  EXPECT_EQ(menu.last().at(0).toString(), "A");
  EXPECT_EQ(menu.last().at(1).toInt(), face);
  EXPECT_EQ(menu.last().at(2).toPoint(), view_->mapToGlobal(at));
  EXPECT_EQ(picked.count(), 0);
  // Over the background a right click asks for nothing.
  click(background(), Qt::RightButton);
  EXPECT_EQ(menu.count(), 1);

  // A right drag still zooms (VTK's trackball: the camera moves along its axis), no menu.
  vtkCamera* camera = scene().renderer()->GetActiveCamera();
  const double distance = camera->GetDistance();
  send(QEvent::MouseButtonPress, at, Qt::RightButton, Qt::RightButton);
  for (int step = 1; step <= 4; ++step) {
    send(QEvent::MouseMove, at + QPoint(0, -10 * step), Qt::NoButton, Qt::RightButton);
  }
  send(QEvent::MouseButtonRelease, at + QPoint(0, -40), Qt::RightButton, Qt::NoButton);
  QApplication::processEvents();
  EXPECT_EQ(menu.count(), 1);
  EXPECT_LT(camera->GetDistance(), 0.95 * distance);
}

TEST_F(WorkcellViewTest, OnlyPickableBodiesAreHoveredAndPicked) {
  const auto [face, at] = visibleFace("A");
  ASSERT_GE(face, 0);
  view_->setPickableBodies({"B"});
  EXPECT_FALSE(view_->pickAt(at).has_value());
  QSignalSpy picked(view_.get(), &WorkcellView::facePicked);
  click(at, Qt::LeftButton);
  EXPECT_EQ(picked.count(), 0);
  view_->setPickableBodies({});
  EXPECT_TRUE(view_->pickAt(at).has_value());
}

class WorkcellViewSolutionTest : public WorkcellViewTest {
 protected:
  void SetUp() override {
    WorkcellViewTest::SetUp();
    if (IsSkipped()) return;
    relations_.setScene(workcell_.scene());
    ASSERT_TRUE(
        relations_.loadTask(QString::fromStdString(test::modelPath("tasks/figure1.task.json"))));
  }
  void show() {
    view_->showSolution(relations_.solution(), relations_.partA(), relations_.partB(),
                        relations_.relations());
  }
  RelationController relations_;
};

TEST_F(WorkcellViewSolutionTest, AnOkSolutionShowsATranslucentGhostOfAAtItsFinalPlace) {
  const StepSolution& s = relations_.solution();
  ASSERT_EQ(s.status, StepSolution::Status::Ok) << s.summary.toStdString();
  show();
  vtkActor* ghost = scene().ghostActor("goal");
  ASSERT_NE(ghost, nullptr);
  EXPECT_TRUE(ghost->GetVisibility());
  EXPECT_LT(ghost->GetProperty()->GetOpacity(), 1.0);
  EXPECT_GT(ghost->GetProperty()->GetOpacity(), 0.0);
  EXPECT_FALSE(ghost->GetPickable());
  const Body& a = workcell_.scene().body("A");
  const Eigen::AlignedBox3d expected = boxAt(*a.geometry, s.a_world);
  const Eigen::AlignedBox3d drawn = boundsOf(ghost);
  EXPECT_LT((drawn.min() - expected.min()).norm(), 1e-6);
  EXPECT_LT((drawn.max() - expected.max()).norm(), 1e-6);
  // A itself has not moved: the ghost is a copy.
  EXPECT_LT(poseError(poseOf(scene().bodyActor("A")->GetUserMatrix()), a.pose), 1e-9);
  EXPECT_TRUE(scene().freedomArrowActors().empty());
  EXPECT_TRUE(scene().faceOverlay("conflict").empty());

  // Nothing to show: everything goes.
  view_->showSolution(StepSolution{}, "A", "B", {});
  EXPECT_EQ(scene().ghostActor("goal"), nullptr);
}

TEST_F(WorkcellViewSolutionTest, AnUnderconstrainedSolutionShowsAnArrowPerFreeDegreeOfFreedom) {
  ASSERT_TRUE(relations_.removeRelation(3));
  ASSERT_TRUE(relations_.removeRelation(1));
  const StepSolution& s = relations_.solution();
  ASSERT_EQ(s.status, StepSolution::Status::Underconstrained) << s.summary.toStdString();
  ASSERT_FALSE(s.free_dof.empty());
  show();
  ASSERT_NE(scene().ghostActor("goal"), nullptr);
  const std::vector<vtkActor*>& arrows = scene().freedomArrowActors();
  ASSERT_EQ(arrows.size(), s.free_dof.size());
  // The arrows are at A's ghost: each glyph's box meets the ghost's box.
  Eigen::AlignedBox3d ghost = boundsOf(scene().ghostActor("goal"));
  for (vtkActor* arrow : arrows) {
    EXPECT_TRUE(arrow->GetVisibility());
    EXPECT_FALSE(boundsOf(arrow).intersection(ghost).isEmpty());
  }
  // A translation arrow lies along its axis (in the world: B's frame times the axis).
  const Pose b_world = s.a_world * s.a_rel.inverse();
  for (std::size_t i = 0; i < arrows.size(); ++i) {
    if (s.free_dof[i].kind != FreeDof::Kind::Translation) continue;
    const Eigen::Vector3d axis = (b_world.linear() * s.free_dof[i].axis).cwiseAbs();
    const Eigen::Vector3d size = boundsOf(arrows[i]).sizes();
    Eigen::Index longest = 0, along = 0;
    size.maxCoeff(&longest);
    axis.maxCoeff(&along);
    EXPECT_EQ(longest, along) << "arrow " << i << " size " << size.transpose();
  }
  // Fully constrained again: the arrows go.
  ASSERT_TRUE(relations_.undo());
  ASSERT_TRUE(relations_.undo());
  ASSERT_EQ(relations_.solution().status, StepSolution::Status::Ok);
  show();
  EXPECT_TRUE(scene().freedomArrowActors().empty());
}

TEST_F(WorkcellViewSolutionTest, AnInconsistentSolutionShowsTheConflictingFacesInRed) {
  ASSERT_TRUE(relations_.setRelationSense(2, Sense::Opposite));
  const StepSolution& s = relations_.solution();
  ASSERT_EQ(s.status, StepSolution::Status::Inconsistent) << s.summary.toStdString();
  show();
  EXPECT_EQ(scene().ghostActor("goal"), nullptr);
  const std::vector<SceneRenderer::FaceRef> faces = scene().faceOverlay("conflict");
  ASSERT_EQ(faces.size(), 2 * s.conflicts.size());
  // Relation 2 is "face 5 of A parallel to face 2 of B": both faces are red.
  EXPECT_NE(std::find(faces.begin(), faces.end(), SceneRenderer::FaceRef("A", 5)), faces.end());
  EXPECT_NE(std::find(faces.begin(), faces.end(), SceneRenderer::FaceRef("B", 2)), faces.end());
  for (vtkActor* actor : scene().faceOverlayActors("conflict")) {
    double rgb[3];
    actor->GetProperty()->GetColor(rgb);
    EXPECT_GT(rgb[0], 0.8);
    EXPECT_LT(rgb[1], 0.3);
  }
  // Resolved: the red goes, the ghost comes back.
  ASSERT_TRUE(relations_.undo());
  show();
  EXPECT_TRUE(scene().faceOverlay("conflict").empty());
  EXPECT_NE(scene().ghostActor("goal"), nullptr);
}

TEST_F(WorkcellViewTest, PicksAreShownOnTheirFaces) {
  view_->showPicks("A", 3, "B", std::nullopt);
  EXPECT_EQ(scene().faceOverlay("pick_a"), (std::vector<SceneRenderer::FaceRef>{{"A", 3}}));
  EXPECT_TRUE(scene().faceOverlay("pick_b").empty());
  view_->showPicks("A", std::nullopt, "B", 1);
  EXPECT_TRUE(scene().faceOverlay("pick_a").empty());
  EXPECT_EQ(scene().faceOverlay("pick_b"), (std::vector<SceneRenderer::FaceRef>{{"B", 1}}));
  // A face B does not have is left out, not drawn somewhere else.
  view_->showPicks("A", std::nullopt, "B", 999);
  EXPECT_TRUE(scene().faceOverlay("pick_b").empty());
}

TEST_F(WorkcellViewTest, APlaybackFrameMovesTheArmTheGripperAndTheHeldPart) {
  const ArmModelPtr arm = workcell_.arm();
  Eigen::VectorXd q = workcell_.configuration();
  for (int i = 0; i < q.size(); ++i) q[i] += 0.1 * (i + 1);
  PlaybackFrame frame;
  frame.q = q;
  frame.tool = arm->toolPose(q);
  frame.opening = 0.02;
  frame.held = "A";
  Pose in_tool = Pose::Identity();
  in_tool.translation() = Eigen::Vector3d(0, 0, 0.12);
  frame.held_pose = frame.tool * in_tool;
  Pose b_pose = workcell_.scene().body("B").pose;
  b_pose.translation() += Eigen::Vector3d(0.05, 0, 0);
  frame.part_poses["B"] = b_pose;
  view_->showPicks("A", 0, "B", std::nullopt);  // an overlay on A follows A
  view_->showPlaybackFrame(frame);

  // Every arm actor at FK(q) times its visual origin, in the order SceneRenderer builds them.
  const std::vector<Pose> links = arm->linkPoses(q);
  std::size_t actor = 0;
  for (std::size_t li = 0; li < arm->links().size(); ++li) {
    for (const LinkGeometry& visual : arm->links()[li].visual) {
      if (!visual.shape) continue;
      ASSERT_LT(actor, scene().armActors().size());
      vtkActor* a = scene().armActors()[actor++];
      EXPECT_LT(poseError(poseOf(a->GetUserMatrix()), links[li] * visual.origin), 1e-9)
          << "link " << arm->links()[li].name;
    }
  }
  EXPECT_EQ(actor, scene().armActors().size());
  // The fingers at the frame's opening.
  const Gripper gripper(workcell_.scene().gripper);
  const Pose mount = frame.tool * gripper.mountPose();
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT(poseError(poseOf(scene().gripperActors()[i]->GetUserMatrix()),
                        mount * gripper.boxPose(i, 0.02)),
              1e-9)
        << Gripper::kBoxNames[static_cast<std::size_t>(i)];
  }
  EXPECT_LT(poseError(poseOf(scene().bodyActor("A")->GetUserMatrix()), frame.held_pose), 1e-9);
  EXPECT_LT(poseError(poseOf(scene().bodyActor("B")->GetUserMatrix()), b_pose), 1e-9);
  ASSERT_EQ(scene().faceOverlayActors("pick_a").size(), 1u);
  EXPECT_LT(
      poseError(poseOf(scene().faceOverlayActors("pick_a")[0]->GetUserMatrix()), frame.held_pose),
      1e-9);
}

TEST_F(WorkcellViewTest, PlanMarkersAndTheLocatedPoseAreDrawnWhereTheyAre) {
  std::vector<PlanMarker> markers(3);
  markers[0].kind = PlanMarker::Kind::Grasp;
  markers[1].kind = PlanMarker::Kind::RegraspPlacement;
  markers[2].kind = PlanMarker::Kind::Placement;
  for (int i = 0; i < 3; ++i) {
    markers[i].pose = test::translation(0.1 * i, 0.5, 0.8);
    markers[i].label = QString("marker %1").arg(i);
  }
  view_->showPlanMarkers(markers);
  ASSERT_EQ(scene().markerCount(), 3);
  for (int i = 0; i < 3; ++i) {
    ASSERT_NE(scene().markerActor(i), nullptr);
    EXPECT_TRUE(boundsOf(scene().markerActor(i)).contains(markers[i].pose.translation()));
  }
  view_->clearPlanMarkers();
  EXPECT_EQ(scene().markerCount(), 0);

  const Body& a = workcell_.scene().body("A");
  const Pose located = test::translation(0.01, 0.02, 0.0) * a.pose;
  view_->showLocatedPose("A", located);
  vtkActor* ghost = scene().ghostActor("located");
  ASSERT_NE(ghost, nullptr);
  EXPECT_LT(ghost->GetProperty()->GetOpacity(), 1.0);
  const Eigen::AlignedBox3d expected = boxAt(*a.geometry, located);
  EXPECT_LT((boundsOf(ghost).min() - expected.min()).norm(), 1e-6);
  view_->clearLocatedPose();
  EXPECT_EQ(scene().ghostActor("located"), nullptr);
}

}  // namespace
}  // namespace handey
