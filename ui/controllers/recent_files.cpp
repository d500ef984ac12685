#include "ui/controllers/recent_files.hpp"

#include <QFileInfo>
#include <QSettings>

namespace handey {

RecentFiles::RecentFiles(QString key, int max_count, QObject* parent)
    : QObject(parent), key_(std::move(key)), max_count_(max_count) {}

QStringList RecentFiles::stored() const { return QSettings().value(key_).toStringList(); }

void RecentFiles::store(const QStringList& files) {
  QSettings settings;
  settings.setValue(key_, files);
  emit changed();
}

QStringList RecentFiles::files() const {
  QStringList out;
  for (const QString& file : stored()) {
    if (QFileInfo::exists(file)) out << file;
  }
  return out;
}

void RecentFiles::add(const QString& path) {
  const QString absolute = QFileInfo(path).absoluteFilePath();
  QStringList files = stored();
  files.removeAll(absolute);
  files.prepend(absolute);
  while (files.size() > max_count_) files.removeLast();
  store(files);
}

void RecentFiles::remove(const QString& path) {
  QStringList files = stored();
  files.removeAll(QFileInfo(path).absoluteFilePath());
  store(files);
}

void RecentFiles::clear() { store({}); }

}  // namespace handey
