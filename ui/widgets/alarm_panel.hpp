#pragma once
// The monitoring mode's alarms: the active alarms prominently, each in its
// severity's colour with its message and since when, and the timeline of raised and cleared
// events below.

#include <QWidget>

class QLabel;
class QListWidget;

namespace handey {

class TeleopController;

class AlarmPanel : public QWidget {
  Q_OBJECT

 public:
  explicit AlarmPanel(TeleopController& teleop, QWidget* parent = nullptr);

  QListWidget& activeList() const { return *active_; }
  QListWidget& timelineList() const { return *timeline_; }
  /// "No alarms", "2 alarms (1 critical)", or why the monitor is off.
  QLabel& summary() const { return *summary_; }

 public slots:
  void refresh();
  /// The latency line alone (every state moves it).
  void refreshLatency();

 private:
  TeleopController& teleop_;
  QLabel* summary_ = nullptr;
  QLabel* latency_ = nullptr;  ///< the monitor's state-to-verdict latency
  QListWidget* active_ = nullptr;
  QListWidget* timeline_ = nullptr;
};

}  // namespace handey
