#include "ui/controllers/message_log.hpp"

namespace handey {

MessageLog::MessageLog(QObject* parent, int capacity) : QObject(parent), capacity_(capacity) {
  qRegisterMetaType<handey::LogEntry>("handey::LogEntry");
}

void MessageLog::follow(const QObject* controller) {
  const QMetaObject* meta = controller->metaObject();
  if (meta->indexOfSignal("statusChanged(QString)") >= 0) {
    connect(controller, SIGNAL(statusChanged(QString)), this, SLOT(info(QString)));
  }
  if (meta->indexOfSignal("errorOccurred(QString)") >= 0) {
    connect(controller, SIGNAL(errorOccurred(QString)), this, SLOT(error(QString)));
  }
}

QString MessageLog::format(const LogEntry& entry) {
  const char* tag = "";
  switch (entry.level) {
    case LogEntry::Level::Info:
      tag = "";
      break;
    case LogEntry::Level::Warning:
      tag = "[warning] ";
      break;
    case LogEntry::Level::Error:
      tag = "[error] ";
      break;
  }
  return QString("%1  %2%3").arg(entry.time.toString("hh:mm:ss"), tag, entry.text);
}

void MessageLog::add(LogEntry::Level level, const QString& text) {
  LogEntry entry{QDateTime::currentDateTime(), level, text};
  entries_.push_back(entry);
  if (entries_.size() > capacity_) entries_.erase(entries_.begin());  // oldest first out
  emit entryAdded(entry);
}

void MessageLog::clear() {
  entries_.clear();
  emit cleared();
}

}  // namespace handey
