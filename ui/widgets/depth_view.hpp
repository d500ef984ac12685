#pragma once
// The depth map as the operator sees it: false colour with a colour bar, the extracted segments
// and the located part's model edges drawn over it (matched in green, the others in magenta),
// and the depth under the cursor. Draws what a PerceptionController gives; no logic of its own.

#include <QString>
#include <QWidget>

namespace handey {

class PerceptionController;

class DepthView : public QWidget {
  Q_OBJECT

 public:
  explicit DepthView(PerceptionController& perception, QWidget* parent = nullptr);

  /// The text shown for the pixel under the cursor ("u 120, v 88: 1.093 m" or "no return").
  const QString& cursorText() const { return cursor_text_; }
  /// Map pixel under a widget position (the image is scaled to fit, aspect kept).
  bool pixelAt(const QPoint& position, int* u, int* v) const;

  static const QColor kMatched;
  static const QColor kUnmatchedModel;
  static const QColor kSegment;

 signals:
  void cursorTextChanged(const QString& text);

 protected:
  void paintEvent(QPaintEvent* event) override;
  void mouseMoveEvent(QMouseEvent* event) override;
  QSize sizeHint() const override { return {480, 400}; }

 private:
  QRectF imageRect() const;

  PerceptionController& perception_;
  QString cursor_text_;
};

}  // namespace handey
