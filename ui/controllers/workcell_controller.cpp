#include "ui/controllers/workcell_controller.hpp"

#include <QFileInfo>
#include <exception>
#include <sstream>

#include "core/common/error.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace {

QString qs(const std::string& text) { return QString::fromStdString(text); }

// The initial joint vector: the saved state, else home, else zeros (with a warning).
Eigen::VectorXd initialConfiguration(const Scene& scene, const ArmModel& arm, QString* warning) {
  const auto from = [](const std::vector<double>& v) {
    return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  };
  if (!scene.state.q.empty()) {
    if (static_cast<int>(scene.state.q.size()) == arm.dof()) return from(scene.state.q);
    *warning = QString("state.q has %1 values but the arm has %2 joints; using home")
                   .arg(scene.state.q.size())
                   .arg(arm.dof());
  }
  if (static_cast<int>(scene.robot.home.size()) == arm.dof()) return from(scene.robot.home);
  if (!scene.robot.home.empty()) {
    *warning = QString("robot.home has %1 values but the arm has %2 joints; using zeros")
                   .arg(scene.robot.home.size())
                   .arg(arm.dof());
  }
  return Eigen::VectorXd::Zero(arm.dof());
}

}  // namespace

WorkcellController::WorkcellController(QObject* parent) : QObject(parent) {}

WorkcellController::~WorkcellController() = default;

bool WorkcellController::saveScene(const QString& path, const Scene* world) {
  if (world == nullptr && !scene_) {
    emit errorOccurred(QString("Cannot save %1: no scene is loaded").arg(path));
    return false;
  }
  try {
    handey::saveScene(world ? *world : *scene_, QFileInfo(path).absoluteFilePath().toStdString());
  } catch (const std::exception& e) {
    emit errorOccurred(QString("Cannot save scene %1: %2").arg(path, qs(e.what())));
    return false;
  }
  if (QFileInfo(path).absoluteFilePath() == scene_path_) modified_ = false;
  emit statusChanged(QString("Scene saved to %1").arg(path));
  return true;
}

bool WorkcellController::loadScene(const QString& path) {
  const std::string file = QFileInfo(path).absoluteFilePath().toStdString();
  emit statusChanged(QString("Loading %1 ...").arg(path));
  QString warning;
  try {
    auto scene = std::make_unique<Scene>(handey::loadScene(file));
    WorkcellPtr model;
    ArmModelPtr arm;
    Eigen::VectorXd q;
    if (!scene->robot.urdf_resolved.empty()) {
      model = Workcell::build(*scene);
      arm = model->armPtr();
      q = initialConfiguration(*scene, *arm, &warning);
    }
    scene_ = std::move(scene);
    model_ = std::move(model);
    arm_ = std::move(arm);
    q_ = std::move(q);
    scene_path_ = qs(file);
    modified_ = false;
  } catch (const InputError& e) {
    emit errorOccurred(QString("Cannot load scene %1: %2").arg(path, qs(e.what())));
    return false;
  } catch (const std::exception& e) {
    // Anything else from a reader (a library's own exception) is still the file's fault.
    emit errorOccurred(QString("Cannot load scene %1: %2").arg(path, qs(e.what())));
    return false;
  }
  if (arm_) {
    for (const std::string& w : arm_->warnings()) emit statusChanged(qs("Robot: " + w));
  }
  if (!warning.isEmpty()) emit statusChanged(warning);
  emit sceneLoaded();
  emit statusChanged(
      QString("Loaded %1: %2 bodies%3")
          .arg(QFileInfo(path).fileName())
          .arg(scene_->bodies().size())
          .arg(arm_ ? QString(", robot %1 (%2 joints)").arg(qs(arm_->name())).arg(arm_->dof())
                    : QString(", no robot")));
  return true;
}

bool WorkcellController::adoptWorld(const Scene& world) {
  if (!scene_) {
    emit errorOccurred("Cannot take the executed world: no scene is loaded");
    return false;
  }
  bool same_bodies = world.bodies().size() == scene_->bodies().size();
  for (const Body& b : world.bodies()) same_bodies = same_bodies && scene_->findBody(b.name);
  if (!same_bodies || world.robot.urdf_resolved != scene_->robot.urdf_resolved) {
    emit errorOccurred(
        "Cannot take the executed world: its bodies or its robot are not the "
        "loaded scene's");
    return false;
  }
  *scene_ = world;
  if (arm_ && static_cast<int>(world.state.q.size()) == arm_->dof()) {
    q_ = Eigen::Map<const Eigen::VectorXd>(world.state.q.data(), arm_->dof());
  }
  modified_ = true;
  emit worldChanged();
  emit configurationChanged();
  emit statusChanged(
      "The world as the execution left it is now every panel's world (the scene "
      "file is unchanged: Save scene as to keep it)");
  return true;
}

bool WorkcellController::setConfiguration(const Eigen::VectorXd& q) {
  if (!arm_) {
    emit errorOccurred("Cannot set the arm configuration: no robot is loaded");
    return false;
  }
  if (q.size() != arm_->dof() || !q.allFinite() || !arm_->withinLimits(q, 1e-9)) {
    std::ostringstream values;
    values << q.transpose();
    emit errorOccurred(QString("Rejected arm configuration [%1]: it needs %2 finite joint "
                               "values inside the joint limits")
                           .arg(qs(values.str()))
                           .arg(arm_->dof()));
    return false;
  }
  q_ = q;
  emit configurationChanged();
  return true;
}

}  // namespace handey
