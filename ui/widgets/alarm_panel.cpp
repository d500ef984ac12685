#include "ui/widgets/alarm_panel.hpp"

#include <QBrush>
#include <QColor>
#include <QLabel>
#include <QListWidget>
#include <QPushButton>
#include <QVBoxLayout>

#include "ui/controllers/teleop_controller.hpp"

namespace handey {
namespace {

QColor severityColour(AlarmSeverity severity) {
  switch (severity) {
    case AlarmSeverity::Critical:
      return QColor("#b00020");
    case AlarmSeverity::Warning:
      return QColor("#b36b00");
    case AlarmSeverity::Info:
      return QColor("#0d47a1");
  }
  return QColor(Qt::black);
}

QString alarmLine(const Alarm& alarm) {
  return QString("%1 %2: %3")
      .arg(QString(toString(alarm.severity)).toUpper(), toString(alarm.kind),
           QString::fromStdString(alarm.message));
}

}  // namespace

AlarmPanel::AlarmPanel(TeleopController& teleop, QWidget* parent)
    : QWidget(parent), teleop_(teleop) {
  auto* layout = new QVBoxLayout(this);
  summary_ = new QLabel(this);
  summary_->setObjectName("AlarmSummary");
  summary_->setWordWrap(true);
  layout->addWidget(summary_);
  latency_ = new QLabel(this);
  latency_->setObjectName("MonitorLatency");
  latency_->setToolTip(
      tr("Median time from an arm state (a jog step, or a state the connected controller "
         "reported) to the monitor's verdict on it, over the last 500"));
  layout->addWidget(latency_);
  active_ = new QListWidget(this);
  active_->setObjectName("ActiveAlarms");
  active_->setToolTip(
      tr("Alarms active now, most severe first, with the time they were raised "
         "(s of teleoperation)"));
  QFont bold = active_->font();
  bold.setBold(true);
  active_->setFont(bold);
  active_->setWordWrap(true);
  layout->addWidget(active_, 2);
  auto* heading = new QLabel(tr("<b>Timeline</b>"), this);
  layout->addWidget(heading);
  timeline_ = new QListWidget(this);
  timeline_->setObjectName("AlarmTimeline");
  timeline_->setToolTip(tr("Every alarm raised and cleared, in order"));
  timeline_->setWordWrap(true);
  layout->addWidget(timeline_, 3);
  auto* clear = new QPushButton(tr("Clear timeline"), this);
  clear->setToolTip(tr("Forget the past events (the active alarms stay)"));
  connect(clear, &QPushButton::clicked, &teleop_, &TeleopController::clearTimeline);
  layout->addWidget(clear);

  // The latency moves with every state: its own label, not the lists.
  connect(&teleop_, &TeleopController::jogged, this, &AlarmPanel::refreshLatency);
  connect(&teleop_, &TeleopController::alarmsChanged, this, &AlarmPanel::refresh);
  connect(&teleop_, &TeleopController::monitoringChanged, this, &AlarmPanel::refresh);
  connect(&teleop_, &TeleopController::sceneChanged, this, &AlarmPanel::refresh);
  refresh();
}

void AlarmPanel::refreshLatency() {
  const double ms = teleop_.monitorLatencyMs();
  if (!teleop_.monitorActive() || ms < 0) {
    latency_->clear();
    return;
  }
  latency_->setText(
      tr("State to verdict %1 ms (median)%2")
          .arg(ms, 0, 'f', 2)
          .arg(teleop_.isWatchingRobot()
                   ? tr(" · watching the controller at %1 Hz").arg(TeleopController::kRobotRateHz)
               : teleop_.jogsRobot() ? tr(" · jogging the controller")
                                     : QString()));
}

void AlarmPanel::refresh() {
  refreshLatency();
  const auto& alarms = teleop_.activeAlarms();
  int critical = 0;
  for (const Alarm& a : alarms) critical += a.severity == AlarmSeverity::Critical ? 1 : 0;
  if (!teleop_.isMonitoring()) {
    summary_->setText(tr("Monitoring off"));
  } else if (!teleop_.monitorActive()) {
    summary_->setText(tr("Monitor off: %1").arg(teleop_.monitorBlocker()));
  } else if (alarms.empty()) {
    summary_->setText(tr("No alarms"));
  } else {
    summary_->setText(tr("<b>%1 alarm(s)</b>, %2 critical").arg(alarms.size()).arg(critical));
  }
  summary_->setStyleSheet(critical > 0 ? "color: #b00020;" : "");
  active_->clear();
  for (const Alarm& a : alarms) {
    auto* item = new QListWidgetItem(
        QString("%1  (since %2 s)").arg(alarmLine(a)).arg(a.raised_at, 0, 'f', 2), active_);
    item->setForeground(QBrush(severityColour(a.severity)));
    item->setData(Qt::UserRole, QString(toString(a.kind)));
    item->setData(Qt::UserRole + 1, QString(toString(a.severity)));
  }
  timeline_->clear();
  for (const AlarmEvent& e : teleop_.timeline()) {
    const bool raised = e.type == AlarmEvent::Type::Raised;
    auto* item = new QListWidgetItem(QString("%1 s  %2  %3")
                                         .arg(e.time, 7, 'f', 2)
                                         .arg(raised ? tr("raised ") : tr("cleared"))
                                         .arg(alarmLine(e.alarm)),
                                     timeline_);
    item->setForeground(QBrush(raised ? severityColour(e.alarm.severity) : QColor(Qt::gray)));
    item->setData(Qt::UserRole, QString(toString(e.alarm.kind)));
    item->setData(Qt::UserRole + 1, raised ? QString("raised") : QString("cleared"));
  }
  if (timeline_->count() > 0) timeline_->scrollToBottom();
}

}  // namespace handey
