// The main window's side of autosave and crash recovery: with a crashed
// session's recovery file in the folder, the window offers it in a non-modal bar; Restore
// brings its relations and mode back into the window's controllers, Discard drops it; the
// window autosaves its own session and closing it removes that file. Needs an X display.

#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <QAction>
#include <QApplication>
#include <QDir>
#include <QFileInfo>
#include <QLabel>
#include <QSettings>
#include <QSurfaceFormat>
#include <QToolBar>
#include <cstdlib>

#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/autosave_controller.hpp"
#include "ui/controllers/message_log.hpp"
#include "ui/controllers/mode_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/main_window.hpp"

namespace handey {
namespace {

qint64 deadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

class RecoveryBarTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::getenv("DISPLAY") || !*std::getenv("DISPLAY")) {
      GTEST_SKIP() << "no X display (DISPLAY unset): run under xvfb-run";
    }
    test::qtApp(QVTKOpenGLNativeWidget::defaultFormat());
    QCoreApplication::setOrganizationName("HandeyTest");
    QCoreApplication::setApplicationName("recovery_bar_test");
    QSettings::setDefaultFormat(QSettings::IniFormat);
    QSettings::setPath(QSettings::IniFormat, QSettings::UserScope,
                       QString::fromStdString(test::tempDir()));
    folder_ = QString::fromStdString(test::tempDir());
    options_.persist_settings = false;
    options_.autosave = true;
    options_.recovery_folder = folder_;
  }

  // Leaves the recovery file of a session that stated three relations in the monitoring mode
  // and then died.
  void leaveCrashedSession() {
    WorkcellController workcell;
    RelationController relations;
    PlanController plans;
    ModeController modes;
    AutosaveController autosave(workcell, relations, plans, modes, folder_);
    autosave.setProcessId(deadPid());
    ASSERT_TRUE(
        workcell.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
    relations.setScene(workcell.scene());
    ASSERT_TRUE(relations.setParts("A", "B"));
    ASSERT_TRUE(relations.addRelationFaces(RelationType::Against, 0, 0));
    ASSERT_TRUE(relations.addRelationFaces(RelationType::Against, 8, 1));
    ASSERT_TRUE(relations.addRelationFaces(RelationType::Parallel, 5, 2, Sense::Same));
    modes.setMode(OperatingMode::Monitoring);
    ASSERT_TRUE(autosave.tick());
    crashed_file_ = autosave.recoveryFile();
  }

  QString folder_;
  QString crashed_file_;
  MainWindow::Options options_;
  MessageLog log_;
  WorkcellController workcell_;
};

TEST_F(RecoveryBarTest, ACrashedSessionIsOfferedAndRestoredFromTheBar) {
  leaveCrashedSession();
  MainWindow window(workcell_, log_, options_);
  // The test writes with tick() below; the timer could write first where the events take long
  // (several times longer under the sanitizers), and tick() would then have nothing new.
  ASSERT_NE(window.autosave(), nullptr);
  window.autosave()->stop();
  window.show();
  QApplication::processEvents();
  auto* bar = window.findChild<QToolBar*>("RecoveryBar");
  ASSERT_NE(bar, nullptr);
  auto* text = bar->findChild<QLabel*>("RecoveryText");
  ASSERT_NE(text, nullptr);
  EXPECT_TRUE(text->text().contains("did not end cleanly")) << text->text().toStdString();
  EXPECT_TRUE(text->text().contains("3 relation(s)")) << text->text().toStdString();
  auto* restore = window.findChild<QAction*>("RestoreSession");
  ASSERT_NE(restore, nullptr);
  restore->trigger();
  QApplication::processEvents();
  QCoreApplication::sendPostedEvents(nullptr, QEvent::DeferredDelete);
  EXPECT_EQ(window.findChild<QToolBar*>("RecoveryBar"), nullptr);  // the offer is gone
  ASSERT_TRUE(workcell_.hasScene());
  EXPECT_EQ(window.relations().relationCount(), 3);
  EXPECT_EQ(window.relations().partA(), "A");
  EXPECT_EQ(window.modes().mode(), OperatingMode::Monitoring);
  EXPECT_FALSE(QFileInfo::exists(crashed_file_));

  // The window's own session is autosaved, and a clean exit removes its file.
  ASSERT_TRUE(window.autosave()->tick());
  const QString own = window.autosave()->recoveryFile();
  EXPECT_TRUE(QFileInfo::exists(own));
  window.close();
  EXPECT_FALSE(QFileInfo::exists(own));
}

TEST_F(RecoveryBarTest, DiscardDropsTheCrashedSessionAndNoBarWithoutOne) {
  leaveCrashedSession();
  {
    MainWindow window(workcell_, log_, options_);
    auto* discard = window.findChild<QAction*>("DiscardSession");
    ASSERT_NE(discard, nullptr);
    discard->trigger();
    EXPECT_FALSE(QFileInfo::exists(crashed_file_));
    EXPECT_EQ(window.relations().relationCount(), 0);
  }
  MainWindow window(workcell_, log_, options_);
  EXPECT_EQ(window.findChild<QToolBar*>("RecoveryBar"), nullptr);
  // Off by default (tests, --screenshot): no autosave at all.
  MainWindow plain(workcell_, log_, {});
  EXPECT_EQ(plain.autosave(), nullptr);
}

}  // namespace
}  // namespace handey
