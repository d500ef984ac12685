#pragma once
// The session's log: every status and error message with its time, kept for the log dock
// (which may be created after the first messages) and for tests.

#include <QDateTime>
#include <QMetaType>
#include <QObject>
#include <QString>
#include <QVector>

namespace handey {

struct LogEntry {
  enum class Level { Info, Warning, Error };
  QDateTime time;
  Level level = Level::Info;
  QString text;
};

class MessageLog : public QObject {
  Q_OBJECT

 public:
  explicit MessageLog(QObject* parent = nullptr, int capacity = 5000);

  const QVector<LogEntry>& entries() const { return entries_; }

  /// Logs a controller's statusChanged(QString) as info and errorOccurred(QString) as errors
  /// (whichever of the two it has), so every controller reports the same way.
  void follow(const QObject* controller);

  /// "hh:mm:ss  [error] text" as the log dock shows it.
  static QString format(const LogEntry& entry);

 public slots:
  void info(const QString& text) { add(LogEntry::Level::Info, text); }
  void warning(const QString& text) { add(LogEntry::Level::Warning, text); }
  void error(const QString& text) { add(LogEntry::Level::Error, text); }
  void add(LogEntry::Level level, const QString& text);
  void clear();

 signals:
  void entryAdded(const handey::LogEntry& entry);
  void cleared();

 private:
  QVector<LogEntry> entries_;
  int capacity_;
};

}  // namespace handey

Q_DECLARE_METATYPE(handey::LogEntry)
