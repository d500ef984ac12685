#include "ui/widgets/workcell_view.hpp"

#include <vtkActor.h>
#include <vtkAxesActor.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkOrientationMarkerWidget.h>
#include <vtkRenderWindowInteractor.h>

#include "ui/controllers/workcell_controller.hpp"

namespace handey {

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
  setToolTip(tr("Left drag: orbit · Shift/middle drag: pan · Wheel: zoom"));
}

WorkcellView::~WorkcellView() = default;

void WorkcellView::showWorkcell(const WorkcellController& workcell) {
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

void WorkcellView::refresh() {
  scene_->renderer()->ResetCameraClippingRange();
  renderWindow()->Render();
  update();
}

}  // namespace handey
