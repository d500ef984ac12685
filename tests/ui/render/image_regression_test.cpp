// Image regression: the Figure-1 workcell rendered off screen in the Home
// view, and the depth view (false colour, segments and the located part's edges) grabbed as
// a widget, compared with baselines PNG in tests/ui/baselines/.
//
// Tolerance: a pixel differs when one of its channels differs by more than 24 (of 255); at most
// 0.5 % of the pixels may differ. Mesa's software renderer is deterministic on one machine, but
// another Mesa, FreeType or font version moves antialiased edges and glyphs by a pixel.
//
// When an image differs (or its baseline is missing) the actual image and a diff image (the
// differing pixels in red over a dimmed copy of the actual one) are written to
// $HANDEY_IMAGE_OUT, else to <temp>/handey-image-out/, and the test prints their paths.
//
// To regenerate the baselines after an intended change of the pictures, run the test with
// HANDEY_UPDATE_BASELINES=1 (under xvfb-run, as the suite does), look at the new PNGs and
// commit them:
//   HANDEY_UPDATE_BASELINES=1 xvfb-run -a -s "-screen 0 1280x1024x24 -noreset"
//   <build>/tests/ui/handey_test_ui_images

#include <gtest/gtest.h>
#include <vtkImageData.h>

#include <QApplication>
#include <QBuffer>
#include <QImage>
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>

#include "core/common/atomic_file.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/perception_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/render/offscreen_render.hpp"
#include "ui/render/scene_renderer.hpp"
#include "ui/widgets/depth_view.hpp"

namespace handey {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 480;
constexpr int kHeight = 360;
constexpr int kChannelTolerance = 24;            // counts of 255
constexpr double kMaxDifferingFraction = 0.005;  // of the pixels

bool envSet(const char* name) {
  const char* v = std::getenv(name);
  return v && *v && std::string(v) != "0";
}

fs::path outputDir() {
  const char* out = std::getenv("HANDEY_IMAGE_OUT");
  fs::path dir = out && *out ? fs::path(out) : fs::temp_directory_path() / "handey-image-out";
  fs::create_directories(dir);
  return dir;
}

void savePng(const QImage& image, const fs::path& path) {
  QByteArray bytes;
  QBuffer buffer(&bytes);
  buffer.open(QIODevice::WriteOnly);
  ASSERT_TRUE(image.save(&buffer, "PNG")) << path;
  writeFileAtomically(path.string(), std::string(bytes.constData(), bytes.size()));
}

QImage toQImage(vtkImageData* image) {
  int dims[3];
  image->GetDimensions(dims);
  const int comps = image->GetNumberOfScalarComponents();
  QImage out(dims[0], dims[1], QImage::Format_RGB888);
  for (int y = 0; y < dims[1]; ++y) {
    // VTK's row 0 is the bottom one.
    const auto* row = static_cast<const unsigned char*>(image->GetScalarPointer(0, y, 0));
    uchar* dst = out.scanLine(dims[1] - 1 - y);
    for (int x = 0; x < dims[0]; ++x) std::memcpy(dst + 3 * x, row + comps * x, 3);
  }
  return out;
}

struct ImageDiff {
  long differing = 0;  ///< pixels with a channel off by more than kChannelTolerance
  int worst = 0;       ///< largest channel difference
  QImage diff;         ///< differing pixels red over a dimmed copy of `actual`
};

// Both RGB888 and of the same size.
ImageDiff compareImages(const QImage& actual, const QImage& baseline) {
  ImageDiff result;
  result.diff = QImage(actual.size(), QImage::Format_RGB888);
  for (int y = 0; y < actual.height(); ++y) {
    const uchar* a = actual.constScanLine(y);
    const uchar* b = baseline.constScanLine(y);
    uchar* d = result.diff.scanLine(y);
    for (int x = 0; x < actual.width(); ++x) {
      int delta = 0;
      for (int c = 0; c < 3; ++c) delta = std::max(delta, std::abs(a[3 * x + c] - b[3 * x + c]));
      result.worst = std::max(result.worst, delta);
      const bool differs = delta > kChannelTolerance;
      result.differing += differs ? 1 : 0;
      const uchar grey = static_cast<uchar>((a[3 * x] + a[3 * x + 1] + a[3 * x + 2]) / 9);
      d[3 * x] = differs ? 255 : grey;
      d[3 * x + 1] = differs ? 0 : grey;
      d[3 * x + 2] = differs ? 0 : grey;
    }
  }
  return result;
}

// Compares with tests/ui/baselines/<name>.png as the header says; writes the baseline instead
// under HANDEY_UPDATE_BASELINES=1.
void expectMatchesBaseline(const QImage& actual_any, const std::string& name) {
  const QImage actual = actual_any.convertToFormat(QImage::Format_RGB888);
  const fs::path baseline_path = fs::path(HANDEY_BASELINE_DIR) / (name + ".png");
  if (envSet("HANDEY_UPDATE_BASELINES")) {
    savePng(actual, baseline_path);
    std::cout << "[ baseline ] wrote " << baseline_path.string() << "\n";
    return;
  }
  const fs::path dir = outputDir();
  const fs::path actual_path = dir / (name + ".actual.png");
  const fs::path diff_path = dir / (name + ".diff.png");
  QImage baseline;
  if (!fs::exists(baseline_path) || !baseline.load(QString::fromStdString(baseline_path))) {
    savePng(actual, actual_path);
    ADD_FAILURE() << "no baseline " << baseline_path.string() << "; the actual image is "
                  << actual_path.string()
                  << " (run with HANDEY_UPDATE_BASELINES=1 to make it the baseline)";
    return;
  }
  baseline = baseline.convertToFormat(QImage::Format_RGB888);
  if (baseline.size() != actual.size()) {
    savePng(actual, actual_path);
    ADD_FAILURE() << name << ": size " << actual.width() << "x" << actual.height()
                  << " differs from the baseline's " << baseline.width() << "x" << baseline.height()
                  << "; the actual image is " << actual_path.string();
    return;
  }
  const ImageDiff result = compareImages(actual, baseline);
  const long differing = result.differing;
  const int worst = result.worst;
  const QImage& diff = result.diff;
  const double fraction = static_cast<double>(differing) / (actual.width() * actual.height());
  std::cout << "[ image    ] " << name << ": " << differing << " pixels (" << 100.0 * fraction
            << " %) differ by more than " << kChannelTolerance << ", largest channel difference "
            << worst << "\n";
  if (fraction > kMaxDifferingFraction) {
    savePng(actual, actual_path);
    savePng(diff, diff_path);
    ADD_FAILURE() << name << ": " << 100.0 * fraction << " % of the pixels differ (at most "
                  << 100.0 * kMaxDifferingFraction << " % may); actual " << actual_path.string()
                  << ", diff " << diff_path.string() << ", baseline " << baseline_path.string();
  }
}

QApplication& app() {
  // The widget grab is the same with or without an X server, and no display is needed.
  if (!QCoreApplication::instance() && qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM")) {
    qputenv("QT_QPA_PLATFORM", "offscreen");
  }
  return test::qtApp();
}

TEST(ImageRegression, Figure1WorkcellInTheHomeView) {
  if (!std::getenv("DISPLAY") || !*std::getenv("DISPLAY")) {
    GTEST_SKIP() << "no X display (DISPLAY unset): run under xvfb-run to render";
  }
  app();
  WorkcellController workcell;
  ASSERT_TRUE(
      workcell.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
  SceneRenderer renderer;
  renderer.setScene(workcell.scene(), workcell.arm(), workcell.configuration());
  OffscreenRender view(renderer, kWidth, kHeight);
  renderer.setView(StandardView::Home);  // fits the window's aspect ratio
  const QImage image = toQImage(view.render());
  ASSERT_EQ(image.width(), kWidth);
  ASSERT_EQ(image.height(), kHeight);
  expectMatchesBaseline(image, "figure1_home");
}

TEST(ImageRegression, DepthViewWithTheLocatedPartsEdges) {
  app();
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  PerceptionController perception;
  DepthView view(perception);
  view.resize(kWidth, kHeight);
  ASSERT_TRUE(perception.acquire(scene, /*seed=*/1));
  ASSERT_TRUE(perception.locate(scene, "A"));
  ASSERT_TRUE(perception.isLocated());
  const QImage image = view.grab().toImage();
  ASSERT_EQ(image.width(), kWidth);
  ASSERT_EQ(image.height(), kHeight);
  expectMatchesBaseline(image, "depth_view");
}

// The comparison itself: noise below the tolerance passes, a changed patch is caught and marked.
TEST(ImageRegression, TheComparisonToleratesNoiseAndCatchesAChange) {
  QImage a(64, 64, QImage::Format_RGB888);
  a.fill(QColor(100, 120, 140));
  QImage noisy = a;
  for (int x = 0; x < 64; ++x) noisy.setPixelColor(x, 10, QColor(110, 140, 150));  // 20 < 24
  const ImageDiff quiet = compareImages(noisy, a);
  EXPECT_EQ(quiet.differing, 0);
  EXPECT_EQ(quiet.worst, 20);

  QImage changed = a;
  for (int y = 0; y < 8; ++y) {
    for (int x = 0; x < 8; ++x) changed.setPixelColor(x, y, QColor(250, 20, 20));
  }
  const ImageDiff loud = compareImages(changed, a);
  EXPECT_EQ(loud.differing, 64);
  EXPECT_GT(64.0 / (64 * 64), kMaxDifferingFraction);  // 1.6 % of the pixels: a failure
  EXPECT_EQ(loud.diff.pixelColor(3, 3), QColor(255, 0, 0));
  EXPECT_NE(loud.diff.pixelColor(30, 30), QColor(255, 0, 0));
}

}  // namespace
}  // namespace handey
