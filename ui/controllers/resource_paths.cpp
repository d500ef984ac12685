#include "ui/controllers/resource_paths.hpp"

#include <QDir>
#include <QFileInfo>

#ifndef HANDEY_MODELS_DIR
#define HANDEY_MODELS_DIR ""
#endif

namespace handey {

QString modelsDir() {
  const QString local = QDir::current().absoluteFilePath("models");
  if (QFileInfo(local + "/scenes").isDir()) return local;
  return QString::fromUtf8(HANDEY_MODELS_DIR);
}

QString defaultScenePath() {
  return QDir(modelsDir()).absoluteFilePath("scenes/figure1.scene.json");
}

}  // namespace handey
