#include "ui/widgets/depth_view.hpp"

#include <gtest/gtest.h>

#include <QApplication>
#include <QMouseEvent>
#include <QSignalSpy>
#include <cstdlib>

#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"
#include "ui/controllers/perception_controller.hpp"

namespace handey {
namespace {

// Pixels that changed from `before` to a colour near `colour` (lines are antialiased).
int changedTo(const QImage& before, const QImage& after, const QColor& colour) {
  int n = 0;
  for (int y = 0; y < after.height(); ++y) {
    for (int x = 0; x < after.width(); ++x) {
      const QColor a = after.pixelColor(x, y);
      if (a == before.pixelColor(x, y)) continue;
      const int d = std::abs(a.red() - colour.red()) + std::abs(a.green() - colour.green()) +
                    std::abs(a.blue() - colour.blue());
      n += d < 90 ? 1 : 0;
    }
  }
  return n;
}

TEST(DepthView, DrawsTheMapTheMatchedEdgesAndTheDepthUnderTheCursor) {
  int argc = 1;
  char name[] = "test";
  char* argv[] = {name};
  QApplication app(argc, argv);
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  PerceptionController perception;
  DepthView view(perception);
  view.resize(700, 520);
  ASSERT_TRUE(perception.acquire(scene, 1));
  const QImage plain = view.grab().toImage();  // the map, nothing drawn over it yet
  ASSERT_TRUE(perception.locate(scene, "A"));
  const QImage drawn = view.grab().toImage();
  // Matched edges in green, unmatched model edges in magenta, both drawn.
  EXPECT_GT(changedTo(plain, drawn, DepthView::kMatched), 30);
  EXPECT_GT(changedTo(plain, drawn, DepthView::kUnmatchedModel), 10);

  // The depth under the cursor: the centre of the image is the table or a part.
  int u = 0, v = 0;
  const QPoint centre(300, 220);
  ASSERT_TRUE(view.pixelAt(centre, &u, &v));
  QSignalSpy spy(&view, &DepthView::cursorTextChanged);
  QMouseEvent move(QEvent::MouseMove, centre, Qt::NoButton, Qt::NoButton, Qt::NoModifier);
  QApplication::sendEvent(&view, &move);
  ASSERT_EQ(spy.count(), 1);
  const std::optional<double> d = perception.depthAt(u, v);
  ASSERT_TRUE(d.has_value());
  EXPECT_TRUE(view.cursorText().contains(QString::number(*d, 'f', 3)))
      << view.cursorText().toStdString();
  // Outside the image: no pixel.
  EXPECT_FALSE(view.pixelAt(QPoint(699, 519), &u, &v));
}

}  // namespace
}  // namespace handey
