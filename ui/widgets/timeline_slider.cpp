#include "ui/widgets/timeline_slider.hpp"

#include <QPainter>
#include <QStyle>
#include <QStyleOptionSlider>
#include <utility>

namespace handey {

TimelineSlider::TimelineSlider(QWidget* parent) : QSlider(Qt::Horizontal, parent) {
  // Room below the groove for the marker ticks.
  setMinimumHeight(28);
}

void TimelineSlider::setTicks(std::vector<Tick> ticks) {
  ticks_ = std::move(ticks);
  update();
}

void TimelineSlider::paintEvent(QPaintEvent* event) {
  QSlider::paintEvent(event);
  if (ticks_.empty() || maximum() <= minimum()) return;
  QStyleOptionSlider option;
  initStyleOption(&option);
  const QRect groove =
      style()->subControlRect(QStyle::CC_Slider, &option, QStyle::SC_SliderGroove, this);
  const QRect handle =
      style()->subControlRect(QStyle::CC_Slider, &option, QStyle::SC_SliderHandle, this);
  // The handle's centre travels from groove.left + handle/2 to groove.right - handle/2.
  const int span = groove.width() - handle.width();
  const int x0 = groove.left() + handle.width() / 2;
  QPainter painter(this);
  painter.setRenderHint(QPainter::Antialiasing);
  for (const Tick& tick : ticks_) {
    const int x = x0 + QStyle::sliderPositionFromValue(minimum(), maximum(), tick.value, span);
    painter.setPen(QPen(tick.color, 2));
    painter.drawLine(x, height() - 9, x, height() - 2);
    painter.setBrush(tick.color);
    painter.drawEllipse(QPoint(x, height() - 10), 2, 2);
  }
}

}  // namespace handey
