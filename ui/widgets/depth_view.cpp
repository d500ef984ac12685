#include "ui/widgets/depth_view.hpp"

#include <QMouseEvent>
#include <QPainter>

#include "ui/controllers/perception_controller.hpp"

namespace handey {

const QColor DepthView::kMatched(40, 220, 60);
const QColor DepthView::kUnmatchedModel(230, 40, 230);
const QColor DepthView::kSegment(255, 255, 255);

namespace {
constexpr int kBarWidth = 14;
constexpr int kMargin = 40;  // room for the bar and its labels
}  // namespace

DepthView::DepthView(PerceptionController& perception, QWidget* parent)
    : QWidget(parent), perception_(perception) {
  setMouseTracking(true);
  setMinimumSize(160, 120);
  connect(&perception_, &PerceptionController::mapChanged, this, qOverload<>(&QWidget::update));
  connect(&perception_, &PerceptionController::locateFinished, this, qOverload<>(&QWidget::update));
}

QRectF DepthView::imageRect() const {
  if (!perception_.hasMap()) return {};
  const double w = perception_.map().width(), h = perception_.map().height();
  const double avail_w = std::max(1, width() - kMargin - 8), avail_h = std::max(1, height() - 8);
  const double scale = std::min(avail_w / w, avail_h / h);
  return {4.0, 4.0, w * scale, h * scale};
}

bool DepthView::pixelAt(const QPoint& position, int* u, int* v) const {
  const QRectF r = imageRect();
  if (r.isEmpty() || !r.contains(position)) return false;
  const double scale = r.width() / perception_.map().width();
  *u = static_cast<int>((position.x() - r.left()) / scale);
  *v = static_cast<int>((position.y() - r.top()) / scale);
  return *u >= 0 && *v >= 0 && *u < perception_.map().width() && *v < perception_.map().height();
}

void DepthView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), palette().window());
  if (!perception_.hasMap()) {
    p.drawText(rect(), Qt::AlignCenter, tr("No depth map: Acquire, or open one"));
    return;
  }
  const QRectF r = imageRect();
  p.drawImage(r, perception_.falseColour());
  const double scale = r.width() / perception_.map().width();
  const auto at = [&](const QPointF& px) {
    return QPointF(r.left() + px.x() * scale, r.top() + px.y() * scale);
  };
  p.setRenderHint(QPainter::Antialiasing);
  p.setClipRect(r);
  for (const auto& s : perception_.segments()) {
    p.setPen(QPen(s.matched ? kMatched : kSegment, s.matched ? 2.0 : 1.0));
    p.drawLine(at(s.a), at(s.b));
  }
  for (const auto& e : perception_.modelEdges()) {
    p.setPen(QPen(e.matched ? kMatched : kUnmatchedModel, 1.5,
                  e.matched ? Qt::SolidLine : Qt::DashLine));
    p.drawLine(at(e.a), at(e.b));
  }
  p.setClipping(false);
  // The colour bar, nearest at the top, with its range.
  const QRect bar(static_cast<int>(r.right()) + 8, static_cast<int>(r.top()), kBarWidth,
                  static_cast<int>(r.height()));
  p.drawImage(bar, perception_.colourBar(kBarWidth, std::max(1, bar.height())));
  p.setPen(palette().windowText().color());
  QFont small = font();
  small.setPointSizeF(small.pointSizeF() * 0.8);
  p.setFont(small);
  p.drawText(QPointF(bar.left(), bar.top() - 1 + small.pointSizeF() + 2),
             QString::number(perception_.minDepth(), 'f', 2));
  p.drawText(QPointF(bar.left(), bar.bottom() - 2),
             QString::number(perception_.maxDepth(), 'f', 2));
}

void DepthView::mouseMoveEvent(QMouseEvent* event) {
  int u = 0, v = 0;
  QString text;
  if (pixelAt(event->pos(), &u, &v)) {
    const std::optional<double> d = perception_.depthAt(u, v);
    text = d ? tr("u %1, v %2: %3 m").arg(u).arg(v).arg(*d, 0, 'f', 3)
             : tr("u %1, v %2: no return").arg(u).arg(v);
  }
  if (text != cursor_text_) {
    cursor_text_ = text;
    setToolTip(text);
    emit cursorTextChanged(text);
  }
}

}  // namespace handey
