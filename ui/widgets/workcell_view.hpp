#pragma once
// The 3-D view of the workcell: a QVTKOpenGLNativeWidget showing a SceneRenderer, with
// trackball-camera navigation (left drag orbits, middle or shift-left pans, wheel zooms), face
// picking (hover highlights, a click without drag picks, a right click asks for a menu) and
// what the panels want shown: the relations' solution, the plan's playback and markers, the
// located part.

#include <QVTKOpenGLNativeWidget.h>

#include <QElapsedTimer>
#include <QPoint>
#include <QString>
#include <QStringList>
#include <QTimer>
#include <memory>
#include <optional>
#include <vector>

#include "core/relations/relation.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/render/scene_renderer.hpp"

class vtkOrientationMarkerWidget;

namespace handey {

class WorkcellController;

class WorkcellView : public QVTKOpenGLNativeWidget {
  Q_OBJECT

 public:
  explicit WorkcellView(QWidget* parent = nullptr);
  ~WorkcellView() override;

  SceneRenderer& sceneRenderer() { return *scene_; }

  /// The face of a pickable body under a widget position (logical pixels, origin top-left),
  /// as the mouse handlers see it.
  std::optional<PickHit> pickAt(const QPoint& position) const;
  /// Widget position (logical pixels, origin top-left) of a world point.
  QPoint widgetPosition(const Eigen::Vector3d& world) const;
  /// A press and release closer than this (pixels) is a click, farther a drag.
  static constexpr int kClickSlop = 4;
  /// Hover picks are at most this often (ms); the last position is always picked.
  static constexpr int kHoverIntervalMs = 30;

 signals:
  /// The face under the cursor changed; ("", -1) when there is none.
  void faceHovered(const QString& body, int face);
  /// A left click (no drag) on a face of a pickable body.
  void facePicked(const QString& body, int face);
  /// A right click (no drag) on a face of a pickable body, at a global screen position.
  void faceContextMenuRequested(const QString& body, int face, const QPoint& global);

 public slots:
  /// Rebuilds the actors from the controller's workcell and resets the camera.
  void showWorkcell(const handey::WorkcellController& workcell);
  /// Moves the arm to the controller's current configuration.
  void updateArm(const handey::WorkcellController& workcell);
  void setStandardView(handey::StandardView view);
  void fitView();
  /// Frames the V-area, where the part lies among the clutter.
  void zoomToVArea();
  /// Frames one body with some of its surroundings.
  void focusOnBody(const QString& name);
  void refresh();

  /// The bodies whose faces hover and click name; empty: every body but clutter.
  void setPickableBodies(const QStringList& bodies);
  /// Hover at a widget position now (what a mouse move does, without the throttle).
  void hoverAt(const QPoint& position);
  void clearHover();

  /// A's final place as a ghost (Ok: green; Underconstrained: amber, with arrows for the free
  /// degrees of freedom), the conflicting relations' faces in red (Inconsistent), nothing for
  /// None and Error.
  void showSolution(const handey::StepSolution& solution, const QString& part_a,
                    const QString& part_b, const std::vector<handey::Relation>& relations);
  /// The faces picked for the next relation (A's in cyan, B's in magenta).
  void showPicks(const QString& part_a, std::optional<int> face_a, const QString& part_b,
                 std::optional<int> face_b);
  /// The workcell at one instant of the plan: the arm, the gripper's opening, every part.
  void showPlaybackFrame(const handey::PlaybackFrame& frame);
  void showPlanMarkers(const std::vector<handey::PlanMarker>& markers);
  void clearPlanMarkers();
  /// Where perception found a part, as a blue ghost.
  void showLocatedPose(const QString& part, const handey::Pose& pose);
  void clearLocatedPose();
  /// The arm the jog commands, faint, beside the arm the controller reports (drawn solid).
  void showCommandedArm(const Eigen::VectorXd& q, double opening);
  void clearCommandedArm();

 protected:
  bool event(QEvent* event) override;

 private:
  void onHoverTimer();

  std::unique_ptr<SceneRenderer> scene_;
  vtkSmartPointer<vtkOrientationMarkerWidget> marker_;

  // Click or drag: where and with which button the press was, and whether it moved since.
  std::optional<QPoint> press_at_;
  Qt::MouseButton press_button_ = Qt::NoButton;
  bool dragged_ = false;

  QElapsedTimer since_hover_;
  QTimer hover_timer_;
  QPoint hover_pending_;
  QString hovered_body_;
  int hovered_face_ = -1;
};

}  // namespace handey
