#include "ui/widgets/workcell_view.hpp"

#include <vtkActor.h>
#include <vtkAxesActor.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkOrientationMarkerWidget.h>
#include <vtkRenderWindowInteractor.h>

#include <QEvent>
#include <QMouseEvent>
#include <algorithm>
#include <cmath>

#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

const Eigen::Vector3d kGoalColor(0.2, 0.9, 0.4);
const Eigen::Vector3d kUnderconstrainedColor(1.0, 0.75, 0.2);
const Eigen::Vector3d kLocatedColor(0.3, 0.6, 1.0);
const Eigen::Vector3d kPickAColor(0.1, 0.9, 1.0);
const Eigen::Vector3d kPickBColor(1.0, 0.3, 0.9);

SceneRenderer::Marker::Kind markerKind(PlanMarker::Kind kind) {
  switch (kind) {
    case PlanMarker::Kind::Grasp:
      return SceneRenderer::Marker::Kind::Grasp;
    case PlanMarker::Kind::RegraspPlacement:
      return SceneRenderer::Marker::Kind::RegraspPlacement;
    case PlanMarker::Kind::Placement:
      break;
  }
  return SceneRenderer::Marker::Kind::Placement;
}

}  // namespace

WorkcellView::WorkcellView(QWidget* parent)
    : QVTKOpenGLNativeWidget(parent), scene_(std::make_unique<SceneRenderer>()) {
  vtkNew<vtkGenericOpenGLRenderWindow> window;
  window->SetAlphaBitPlanes(1);
  window->SetMultiSamples(0);  // depth peeling needs it off; FXAA smooths the edges instead
  setRenderWindow(window);
  window->AddRenderer(scene_->renderer());
  vtkNew<vtkInteractorStyleTrackballCamera> style;
  interactor()->SetInteractorStyle(style);

  // World axes in the corner, so the orientation is never lost while orbiting.
  vtkNew<vtkAxesActor> axes;
  marker_ = vtkSmartPointer<vtkOrientationMarkerWidget>::New();
  marker_->SetOrientationMarker(axes);
  marker_->SetInteractor(interactor());
  marker_->SetViewport(0.0, 0.0, 0.14, 0.2);
  marker_->SetEnabled(1);
  marker_->InteractiveOff();
  setToolTip(
      tr("Left drag: orbit · Shift/middle drag: pan · Wheel: zoom · Click a face: pick it · "
         "Right click a face: relations"));
  setMouseTracking(true);  // hover highlights need moves without a button
  hover_timer_.setSingleShot(true);
  connect(&hover_timer_, &QTimer::timeout, this, &WorkcellView::onHoverTimer);
}

WorkcellView::~WorkcellView() = default;

void WorkcellView::showWorkcell(const WorkcellController& workcell) {
  // Rebuilding drops every overlay, the hover highlight among them.
  hovered_body_.clear();
  hovered_face_ = -1;
  if (!workcell.hasScene()) {
    scene_->clear();
  } else {
    scene_->setScene(workcell.scene(), workcell.arm(), workcell.configuration());
    scene_->setView(StandardView::Home);
  }
  refresh();
}

void WorkcellView::updateArm(const WorkcellController& workcell) {
  if (!workcell.hasScene()) return;
  scene_->setArmConfiguration(workcell.configuration(), workcell.scene().state.gripper_opening);
  refresh();
}

void WorkcellView::setStandardView(StandardView view) {
  scene_->setView(view);
  refresh();
}

void WorkcellView::fitView() {
  scene_->fitView();
  refresh();
}

void WorkcellView::zoomToVArea() {
  scene_->focusOn(scene_->vArea(), 1.05);
  refresh();
}

void WorkcellView::focusOnBody(const QString& name) {
  if (vtkActor* actor = scene_->bodyActor(name.toStdString())) {
    double b[6];
    actor->GetBounds(b);
    scene_->focusOn(
        Eigen::AlignedBox3d(Eigen::Vector3d(b[0], b[2], b[4]), Eigen::Vector3d(b[1], b[3], b[5])),
        0.35);
    refresh();
  }
}

std::optional<PickHit> WorkcellView::pickAt(const QPoint& position) const {
  const double ratio = devicePixelRatioF();
  const int* size = renderWindow()->GetSize();
  // The interactor's convention: display y up, from the window's bottom row.
  const double x = position.x() * ratio;
  const double y = size[1] - position.y() * ratio - 1.0;
  return scene_->pickFace(x, y);
}

QPoint WorkcellView::widgetPosition(const Eigen::Vector3d& world) const {
  const double ratio = devicePixelRatioF();
  const int* size = renderWindow()->GetSize();
  const Eigen::Vector2d display = scene_->project(world);
  return {static_cast<int>(std::lround(display.x() / ratio)),
          static_cast<int>(std::lround((size[1] - 1.0 - display.y()) / ratio))};
}

bool WorkcellView::event(QEvent* event) {
  switch (event->type()) {
    case QEvent::MouseButtonPress: {
      const auto* mouse = static_cast<QMouseEvent*>(event);
      press_at_ = mouse->pos();
      press_button_ = mouse->button();
      dragged_ = false;
      hover_timer_.stop();
      break;
    }
    case QEvent::MouseMove: {
      const auto* mouse = static_cast<QMouseEvent*>(event);
      if (mouse->buttons() != Qt::NoButton) {
        if (press_at_ && (mouse->pos() - *press_at_).manhattanLength() > kClickSlop) {
          dragged_ = true;
        }
        break;  // navigating: no hover picks while the camera moves
      }
      if (!since_hover_.isValid() || since_hover_.elapsed() >= kHoverIntervalMs) {
        hover_timer_.stop();
        hoverAt(mouse->pos());
      } else {
        // Too soon after the last pick: pick the latest position when the interval is over,
        // so the highlight never lags behind where the cursor stopped.
        hover_pending_ = mouse->pos();
        if (!hover_timer_.isActive()) {
          hover_timer_.start(std::max<int>(1, kHoverIntervalMs - since_hover_.elapsed()));
        }
      }
      break;
    }
    case QEvent::MouseButtonRelease: {
      const auto* mouse = static_cast<QMouseEvent*>(event);
      const QPoint at = mouse->pos();
      const QPoint global = mouse->globalPos();
      const Qt::MouseButton button = mouse->button();
      const bool click = press_at_ && !dragged_ && button == press_button_ &&
                         (at - *press_at_).manhattanLength() <= kClickSlop;
      press_at_.reset();
      // VTK sees the release first, so its interaction (orbit, pan, zoom) ends as always.
      const bool handled = QVTKOpenGLNativeWidget::event(event);
      if (click && (button == Qt::LeftButton || button == Qt::RightButton)) {
        if (const std::optional<PickHit> hit = pickAt(at)) {
          const QString body = QString::fromStdString(hit->info.name);
          if (button == Qt::LeftButton) {
            emit facePicked(body, hit->face);
          } else {
            emit faceContextMenuRequested(body, hit->face, global);
          }
        }
      }
      return handled;
    }
    case QEvent::Leave:
      hover_timer_.stop();
      clearHover();
      break;
    default:
      break;
  }
  return QVTKOpenGLNativeWidget::event(event);
}

void WorkcellView::onHoverTimer() {
  if (press_at_) return;  // a button went down meanwhile
  hoverAt(hover_pending_);
}

void WorkcellView::hoverAt(const QPoint& position) {
  since_hover_.restart();
  const std::optional<PickHit> hit = pickAt(position);
  const QString body = hit ? QString::fromStdString(hit->info.name) : QString();
  const int face = hit ? hit->face : -1;
  if (body == hovered_body_ && face == hovered_face_) return;
  hovered_body_ = body;
  hovered_face_ = face;
  if (hit) {
    scene_->highlightFace(hit->info.name, face);
  } else {
    scene_->clearHover();
  }
  refresh();
  emit faceHovered(body, face);
}

void WorkcellView::clearHover() {
  if (hovered_body_.isEmpty() && hovered_face_ < 0) return;
  hovered_body_.clear();
  hovered_face_ = -1;
  scene_->clearHover();
  refresh();
  emit faceHovered(QString(), -1);
}

void WorkcellView::setPickableBodies(const QStringList& bodies) {
  std::vector<std::string> names;
  for (const QString& body : bodies) names.push_back(body.toStdString());
  scene_->setPickable(std::move(names));
  if (!hovered_body_.isEmpty() && !scene_->isPickable(hovered_body_.toStdString())) {
    clearHover();
  }
}

void WorkcellView::showSolution(const StepSolution& solution, const QString& part_a,
                                const QString& part_b, const std::vector<Relation>& relations) {
  scene_->clearGhost("goal");
  scene_->clearFreedomArrows();
  scene_->clearFaceOverlay("conflict");
  const std::string a = part_a.toStdString();
  const std::string b = part_b.toStdString();
  switch (solution.status) {
    case StepSolution::Status::Ok:
    case StepSolution::Status::Underconstrained: {
      const bool ok = solution.status == StepSolution::Status::Ok;
      scene_->setGhost("goal", a, solution.a_world, ok ? kGoalColor : kUnderconstrainedColor);
      const PolyhedronPtr geometry = scene_->bodyGeometry(a);
      if (!solution.free_dof.empty() && geometry) {
        // The free axes are in B's frame as the solver had it: a_world = B * a_rel.
        const Pose b_world = solution.a_world * solution.a_rel.inverse();
        const Eigen::Vector3d anchor = solution.a_world * geometry->bounds().center();
        const double size = std::clamp(1.2 * geometry->bounds().diagonal().norm(), 0.03, 0.3);
        scene_->setFreedomArrows(b_world, solution.free_dof, anchor, size);
      }
      break;
    }
    case StepSolution::Status::Inconsistent: {
      std::vector<SceneRenderer::FaceRef> faces;
      const auto resolved = [](const std::vector<int>& faces_of, const Feature& feature,
                               int index) {
        if (index < static_cast<int>(faces_of.size()) && faces_of[index] >= 0) {
          return faces_of[index];
        }
        return feature.face.value_or(-1);
      };
      for (int c : solution.conflicts) {
        if (c < 0 || c >= static_cast<int>(relations.size())) continue;
        const Relation& r = relations[static_cast<std::size_t>(c)];
        faces.emplace_back(a, resolved(solution.report.face_a, r.a, c));
        faces.emplace_back(b, resolved(solution.report.face_b, r.b, c));
      }
      scene_->setConflictFaces(faces);
      break;
    }
    case StepSolution::Status::None:
    case StepSolution::Status::Error:
      break;
  }
  refresh();
}

void WorkcellView::showPicks(const QString& part_a, std::optional<int> face_a,
                             const QString& part_b, std::optional<int> face_b) {
  scene_->clearFaceOverlay("pick_a");
  scene_->clearFaceOverlay("pick_b");
  if (face_a) scene_->setFaceOverlay("pick_a", {{part_a.toStdString(), *face_a}}, kPickAColor);
  if (face_b) scene_->setFaceOverlay("pick_b", {{part_b.toStdString(), *face_b}}, kPickBColor);
  refresh();
}

void WorkcellView::showPlaybackFrame(const PlaybackFrame& frame) {
  scene_->setArmConfiguration(frame.q, frame.opening);
  for (const auto& [part, pose] : frame.part_poses) scene_->setBodyPose(part, pose);
  if (frame.held) scene_->setBodyPose(*frame.held, frame.held_pose);
  refresh();
}

void WorkcellView::showPlanMarkers(const std::vector<PlanMarker>& markers) {
  std::vector<SceneRenderer::Marker> glyphs;
  for (const PlanMarker& marker : markers) {
    glyphs.push_back({markerKind(marker.kind), marker.pose, marker.label.toStdString()});
  }
  scene_->setMarkers(glyphs);
  refresh();
}

void WorkcellView::clearPlanMarkers() {
  scene_->clearMarkers();
  refresh();
}

void WorkcellView::showLocatedPose(const QString& part, const Pose& pose) {
  scene_->setGhost("located", part.toStdString(), pose, kLocatedColor, 0.4);
  refresh();
}

void WorkcellView::clearLocatedPose() {
  scene_->clearGhost("located");
  refresh();
}

void WorkcellView::showCommandedArm(const Eigen::VectorXd& q, double opening) {
  scene_->setArmGhost(q, opening);
  refresh();
}

void WorkcellView::clearCommandedArm() {
  if (scene_->armGhostActors().empty()) return;
  scene_->clearArmGhost();
  refresh();
}

void WorkcellView::refresh() {
  scene_->renderer()->ResetCameraClippingRange();
  renderWindow()->Render();
  update();
}

}  // namespace handey
