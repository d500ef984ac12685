#pragma once
// Holds the workcell the operator works on: the workcell model built once when the scene is
// loaded (arm, collision worlds, localizers: core/cell/workcell.hpp), which it hands to the
// other panels, the current world (a state of that model: parts moved, the arm's state) and
// the current arm configuration. Every load error becomes a signal with a message naming the
// file; nothing throws out of this class into the Qt event loop.

#include <Eigen/Core>
#include <QObject>
#include <QString>
#include <memory>

#include "core/cell/workcell.hpp"
#include "core/robot/arm_model.hpp"
#include "core/world/scene.hpp"

namespace handey {

class WorkcellController : public QObject {
  Q_OBJECT

 public:
  explicit WorkcellController(QObject* parent = nullptr);
  ~WorkcellController() override;

  bool hasScene() const { return scene_ != nullptr; }
  /// The loaded scene; only valid while hasScene().
  const Scene& scene() const { return *scene_; }
  /// Null when no scene is loaded or the scene has no robot.
  ArmModelPtr arm() const { return arm_; }
  /// The workcell model of the loaded scene, shared with whoever plans, jogs or monitors in
  /// it; null when no scene is loaded or the scene has no robot. scene() is a state of it.
  WorkcellPtr model() const { return model_; }
  /// Current joint vector (size arm()->dof(), empty without arm).
  const Eigen::VectorXd& configuration() const { return q_; }
  /// Path of the loaded scene file ("" if none).
  const QString& scenePath() const { return scene_path_; }
  /// The current world differs from the scene file (an execution moved parts, the arm).
  bool isModified() const { return modified_; }

 public slots:
  /// Loads a scene file and its robot. On success replaces the current workcell and emits
  /// sceneLoaded(); on failure keeps the current one, emits errorOccurred() and returns false.
  bool loadScene(const QString& path);
  /// Sets the arm configuration; rejects (errorOccurred) a vector of the wrong size, with
  /// non-finite entries or outside the joint limits.
  bool setConfiguration(const Eigen::VectorXd& q);
  /// Writes `world` (the operator's model, e.g. as an execution left it; null: the loaded
  /// scene) atomically to `path`, mesh and robot paths rewritten relative to it. On failure
  /// emits errorOccurred naming the file and returns false; the old file is left whole.
  bool saveScene(const QString& path, const handey::Scene* world = nullptr);
  /// Makes `world` (as an execution left the loaded scene: parts moved, the arm's state) the
  /// current world: scene() returns it from now on, the configuration follows its state,
  /// isModified() is true until the next load or a save onto the scene file, and worldChanged()
  /// tells every panel.
  /// Refused (errorOccurred, false) without a loaded scene or for a world of other bodies or
  /// another robot.
  bool adoptWorld(const handey::Scene& world);

 signals:
  void sceneLoaded();
  /// The current world was replaced by adoptWorld() (the scene file is unchanged).
  void worldChanged();
  void configurationChanged();
  /// A routine progress message for the status bar and the log.
  void statusChanged(const QString& message);
  /// A failure the operator must see (status area and log); the state is unchanged.
  void errorOccurred(const QString& message);

 private:
  std::unique_ptr<Scene> scene_;
  WorkcellPtr model_;
  ArmModelPtr arm_;
  Eigen::VectorXd q_;
  QString scene_path_;
  bool modified_ = false;
};

}  // namespace handey
