#pragma once
// The 3-D view of the workcell: a QVTKOpenGLNativeWidget showing a SceneRenderer, with
// trackball-camera navigation (left drag orbits, middle or shift-left pans, wheel zooms).

#include <QVTKOpenGLNativeWidget.h>

#include <memory>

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

 private:
  std::unique_ptr<SceneRenderer> scene_;
  vtkSmartPointer<vtkOrientationMarkerWidget> marker_;
};

}  // namespace handey
