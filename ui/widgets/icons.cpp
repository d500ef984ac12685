#include "ui/widgets/icons.hpp"

#include <QPainter>
#include <QPainterPath>
#include <QPixmap>
#include <QPolygonF>

namespace handey {
namespace {

constexpr int kSize = 32;
const QColor kOutline(60, 64, 72);
const QColor kPlain(225, 228, 234);
const QColor kLit(70, 130, 220);

QPixmap blank() {
  QPixmap pixmap(kSize, kSize);
  pixmap.fill(Qt::transparent);
  return pixmap;
}

// An isometric cube; `lit` says which faces (0 top, 1 front, 2 right) are highlighted.
void drawCube(QPainter& p, const bool lit[3], double scale = 1.0, QPointF offset = {}) {
  auto pt = [&](double x, double y) { return QPointF(x * scale, y * scale) + offset; };
  const QPolygonF top({pt(16, 5), pt(28, 11), pt(16, 17), pt(4, 11)});
  const QPolygonF front({pt(4, 11), pt(16, 17), pt(16, 29), pt(4, 23)});
  const QPolygonF right({pt(16, 17), pt(28, 11), pt(28, 23), pt(16, 29)});
  const QPolygonF faces[3] = {top, front, right};
  p.setPen(QPen(kOutline, 1.4));
  for (int i = 0; i < 3; ++i) {
    p.setBrush(lit[i] ? kLit.lighter(100 + 15 * i) : kPlain.darker(100 + 8 * i));
    p.drawPolygon(faces[i]);
  }
}

}  // namespace

QIcon viewIcon(StandardView view) {
  QPixmap pixmap = blank();
  QPainter p(&pixmap);
  p.setRenderHint(QPainter::Antialiasing);
  switch (view) {
    case StandardView::Home: {
      // A house: the home view.
      QPainterPath house;
      house.moveTo(16, 4);
      house.lineTo(29, 15);
      house.lineTo(25, 15);
      house.lineTo(25, 28);
      house.lineTo(7, 28);
      house.lineTo(7, 15);
      house.lineTo(3, 15);
      house.closeSubpath();
      p.setPen(QPen(kOutline, 1.4));
      p.setBrush(kPlain);
      p.drawPath(house);
      p.setBrush(kLit);
      p.drawRect(QRectF(13, 19, 6, 9));
      break;
    }
    case StandardView::VArea: {
      // The V-area: a dashed box on the table with a part in it.
      p.setPen(QPen(QColor(30, 160, 70), 2.0, Qt::DashLine));
      p.setBrush(Qt::NoBrush);
      p.drawPolygon(QPolygonF({QPointF(3, 20), QPointF(16, 13), QPointF(29, 20), QPointF(16, 27)}));
      p.setPen(QPen(kOutline, 1.2));
      p.setBrush(QColor(215, 95, 50));
      p.drawPolygon(QPolygonF({QPointF(12, 19), QPointF(16, 17), QPointF(20, 19), QPointF(20, 13),
                               QPointF(16, 11), QPointF(12, 13)}));
      break;
    }
    default: {
      bool lit[3] = {false, false, false};
      if (view == StandardView::Top) lit[0] = true;
      if (view == StandardView::Front || view == StandardView::Back) lit[1] = true;
      if (view == StandardView::Right || view == StandardView::Left) lit[2] = true;
      if (view == StandardView::Iso) lit[0] = lit[1] = lit[2] = true;
      drawCube(p, lit);
      break;
    }
  }
  p.end();
  return QIcon(pixmap);
}

QIcon fitViewIcon() {
  QPixmap pixmap = blank();
  QPainter p(&pixmap);
  p.setRenderHint(QPainter::Antialiasing);
  const bool lit[3] = {false, false, false};
  drawCube(p, lit, 0.6, QPointF(6.4, 6.2));
  // Corner brackets: the frame the view is fitted to.
  p.setPen(QPen(kLit, 2.2, Qt::SolidLine, Qt::SquareCap));
  const int a = 3, b = 29, l = 7;
  p.drawLine(a, a, a + l, a);
  p.drawLine(a, a, a, a + l);
  p.drawLine(b, a, b - l, a);
  p.drawLine(b, a, b, a + l);
  p.drawLine(a, b, a + l, b);
  p.drawLine(a, b, a, b - l);
  p.drawLine(b, b, b - l, b);
  p.drawLine(b, b, b, b - l);
  p.end();
  return QIcon(pixmap);
}

}  // namespace handey
