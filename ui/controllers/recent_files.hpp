#pragma once
// The most recently opened files of one kind (scenes now, tasks and plans later), most recent
// first, kept in QSettings between runs.

#include <QObject>
#include <QString>
#include <QStringList>

namespace handey {

class RecentFiles : public QObject {
  Q_OBJECT

 public:
  /// `key` is the QSettings key (e.g. "recent/scenes").
  explicit RecentFiles(QString key, int max_count = 8, QObject* parent = nullptr);

  /// Existing files only, most recent first.
  QStringList files() const;

 public slots:
  /// Moves (or adds) a file to the front, as an absolute path.
  void add(const QString& path);
  void remove(const QString& path);
  void clear();

 signals:
  void changed();

 private:
  QStringList stored() const;
  void store(const QStringList& files);

  QString key_;
  int max_count_;
};

}  // namespace handey
