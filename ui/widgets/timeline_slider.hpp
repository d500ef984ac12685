#pragma once
// The plan's timeline: a horizontal slider that also draws a tick at each plan marker (grasp,
// regrasp placement, placement), coloured by kind, so the operator sees where they fall.

#include <QColor>
#include <QSlider>
#include <QString>
#include <vector>

namespace handey {

class TimelineSlider : public QSlider {
  Q_OBJECT

 public:
  struct Tick {
    int value = 0;  ///< in the slider's range
    QColor color;
    QString label;
  };

  explicit TimelineSlider(QWidget* parent = nullptr);

  void setTicks(std::vector<Tick> ticks);
  const std::vector<Tick>& ticks() const { return ticks_; }

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  std::vector<Tick> ticks_;
};

}  // namespace handey
