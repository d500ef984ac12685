// MainWindow wiring: a loaded scene reaches the view, the title, the status area, the log
// and the recent files; a failed load shows in the status area without a dialog and keeps
// the workcell; the window layout is kept between runs. Needs an X display with OpenGL.

#include "ui/widgets/main_window.hpp"

#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>
#include <vtkCamera.h>
#include <vtkRenderer.h>

#include <QAction>
#include <QApplication>
#include <QLabel>
#include <QMouseEvent>
#include <QPlainTextEdit>
#include <QSettings>
#include <QSurfaceFormat>
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "tests/support/test_support.hpp"
#include "ui/controllers/message_log.hpp"
#include "ui/controllers/recent_files.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/workcell_view.hpp"

namespace handey {
namespace {

class MainWindowTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::getenv("DISPLAY") || !*std::getenv("DISPLAY")) {
      GTEST_SKIP() << "no X display (DISPLAY unset): run under xvfb-run";
    }
    // Made once and never destroyed: destroying a QApplication during static destruction
    // at exit crashes in Qt's post routines.
    static QApplication* app = [] {
      QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
      static int argc = 1;
      static char name[] = "handey_test_ui_window";
      static char* argv[] = {name, nullptr};
      return new QApplication(argc, argv);
    }();
    (void)app;
    QCoreApplication::setOrganizationName("HandeyTest");
    QCoreApplication::setApplicationName("main_window_test");
    QSettings::setDefaultFormat(QSettings::IniFormat);
    QSettings::setPath(QSettings::IniFormat, QSettings::UserScope,
                       QString::fromStdString(test::tempDir()));
    QSettings().clear();
    log_.follow(&workcell_);
  }

  QLabel* statusArea(MainWindow& window) { return window.findChild<QLabel*>("StatusArea"); }

  const QString figure1_ = QString::fromStdString(test::modelPath("scenes/figure1.scene.json"));
  MessageLog log_;
  WorkcellController workcell_;
};

TEST_F(MainWindowTest, ALoadedSceneReachesViewTitleStatusLogAndRecentFiles) {
  MainWindow window(workcell_, log_, {});
  window.show();
  QApplication::processEvents();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  EXPECT_TRUE(window.windowTitle().contains("figure1.scene.json"))
      << window.windowTitle().toStdString();
  EXPECT_EQ(window.view().sceneRenderer().bodyActorCount(),
            static_cast<int>(workcell_.scene().bodies().size()));
  ASSERT_NE(statusArea(window), nullptr);
  EXPECT_TRUE(statusArea(window)->text().contains("bodies"));
  auto* log_text = window.findChild<QPlainTextEdit*>();
  ASSERT_NE(log_text, nullptr);
  EXPECT_TRUE(log_text->toPlainText().contains("Loaded figure1.scene.json"));
  EXPECT_EQ(RecentFiles("recent/scenes").files().value(0), workcell_.scenePath());
}

TEST_F(MainWindowTest, AFailedLoadShowsInTheStatusAreaAndKeepsTheWorkcell) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  const int bodies = window.view().sceneRenderer().bodyActorCount();
  window.openScene(QString::fromStdString(test::tempDir() + "/absent.scene.json"));
  QApplication::processEvents();
  EXPECT_TRUE(statusArea(window)->text().contains("absent.scene.json"))
      << statusArea(window)->text().toStdString();
  EXPECT_TRUE(statusArea(window)->styleSheet().contains("color"));
  EXPECT_TRUE(window.findChild<QPlainTextEdit*>()->toPlainText().contains("[error]"));
  EXPECT_EQ(window.view().sceneRenderer().bodyActorCount(), bodies);
  EXPECT_TRUE(window.windowTitle().contains("figure1.scene.json"));
}

TEST_F(MainWindowTest, WindowGeometryIsKeptBetweenRuns) {
  {
    MainWindow window(workcell_, log_, {});
    window.show();
    window.resize(900, 640);
    QApplication::processEvents();
    window.close();
  }
  EXPECT_FALSE(QSettings().value("main_window/geometry").toByteArray().isEmpty());
  MainWindow again(workcell_, log_, {});
  EXPECT_EQ(again.size(), QSize(900, 640));

  // --screenshot windows neither restore nor save the layout.
  MainWindow batch(workcell_, log_, {/*persist_settings=*/false});
  EXPECT_EQ(batch.size(), QSize(1280, 800));
}

Eigen::Vector3d viewDirection(MainWindow& window) {
  vtkCamera* camera = window.view().sceneRenderer().renderer()->GetActiveCamera();
  return Eigen::Map<const Eigen::Vector3d>(camera->GetDirectionOfProjection()).normalized();
}

TEST_F(MainWindowTest, StandardViewShortcutsPointTheCamera) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  const auto trigger = [&](const QString& key) {
    for (QAction* action : window.findChildren<QAction*>()) {
      if (action->shortcut() == QKeySequence(key)) {
        action->trigger();
        return true;
      }
    }
    return false;
  };
  ASSERT_TRUE(trigger("7"));  // top
  EXPECT_NEAR(viewDirection(window).z(), -1.0, 1e-6);
  ASSERT_TRUE(trigger("1"));  // front: looking along +y
  EXPECT_NEAR(viewDirection(window).y(), 1.0, 1e-6);
  ASSERT_TRUE(trigger("3"));  // right side: looking along -x
  EXPECT_NEAR(viewDirection(window).x(), -1.0, 1e-6);
  ASSERT_TRUE(trigger("F"));  // fit keeps the direction
  EXPECT_NEAR(viewDirection(window).x(), -1.0, 1e-6);
}

TEST_F(MainWindowTest, DraggingWithTheLeftButtonOrbitsTheCamera) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  const Eigen::Vector3d before = viewDirection(window);
  QWidget* view = &window.view();
  const QPoint start = view->rect().center();
  const auto send = [&](QEvent::Type type, QPoint at, Qt::MouseButtons buttons) {
    QMouseEvent event(type, at, view->mapToGlobal(at), Qt::LeftButton, buttons, Qt::NoModifier);
    QApplication::sendEvent(view, &event);
  };
  send(QEvent::MouseButtonPress, start, Qt::LeftButton);
  for (int step = 1; step <= 10; ++step) {
    send(QEvent::MouseMove, start + QPoint(12 * step, 0), Qt::LeftButton);
  }
  send(QEvent::MouseButtonRelease, start + QPoint(120, 0), Qt::NoButton);
  QApplication::processEvents();
  const Eigen::Vector3d after = viewDirection(window);
  EXPECT_GT(std::acos(std::clamp(before.dot(after), -1.0, 1.0)), 0.1)
      << "before " << before.transpose() << " after " << after.transpose();
}

}  // namespace
}  // namespace handey
