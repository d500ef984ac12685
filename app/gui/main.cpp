// handey: the workstation window. Wiring only: options, the controllers, the main window.

#include <QVTKOpenGLNativeWidget.h>

#include <QApplication>
#include <QCommandLineParser>
#include <QDockWidget>
#include <QFileInfo>
#include <QSurfaceFormat>
#include <QTimer>
#include <exception>
#include <functional>
#include <iostream>

#include "ui/controllers/message_log.hpp"
#include "ui/controllers/perception_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/resource_paths.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/render/scene_renderer.hpp"
#include "ui/widgets/main_window.hpp"
#include "ui/widgets/workcell_view.hpp"

int main(int argc, char** argv) {
  try {
    QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
    QApplication app(argc, argv);
    // These name the settings file every QSettings() of the window opens. Qt writes it under a
    // lock file, through a temporary renamed over it (QSettings::isAtomicSyncRequired is true
    // by default), so a crash never leaves it half written. The autosave's recovery files go
    // to QStandardPaths::AppDataLocation, also named by these.
    QApplication::setOrganizationName("Handey");
    QApplication::setApplicationName("handey");
    QApplication::setApplicationVersion("0.1.0");

    QCommandLineParser parser;
    parser.setApplicationDescription(
        "Handey: task-level robot programming workstation. Opens SCENE (default: the "
        "bundled Figure-1 workcell) in the 3-D view.");
    parser.addHelpOption();
    parser.addVersionOption();
    parser.addPositionalArgument("SCENE", "Scene file (*.scene.json).", "[SCENE]");
    const QCommandLineOption screenshot(
        "screenshot", "Render the window after loading into FILE (PNG) and exit.", "FILE");
    parser.addOption(screenshot);
    const QCommandLineOption view_option(
        "view", "Initial camera: home, front, back, left, right, top, iso or v-area.", "NAME",
        "home");
    parser.addOption(view_option);
    const QCommandLineOption task_option("task", "Open the task file TASK after the scene.",
                                         "TASK");
    parser.addOption(task_option);
    const QCommandLineOption plan_option(
        "plan", "Plan the task at once (with --task); the preview stops at its first grasp.");
    parser.addOption(plan_option);
    const QCommandLineOption locate_option(
        "locate", "Take a depth map and locate PART at once; the Perception panel shows it.",
        "PART");
    parser.addOption(locate_option);
    parser.process(app);  // --help and --version print and exit here

    const QStringList positional = parser.positionalArguments();
    if (positional.size() > 1) {
      std::cerr << "handey: at most one SCENE argument\n";
      return 2;
    }
    const QString scene_path =
        positional.isEmpty() ? handey::defaultScenePath() : positional.front();
    const bool batch = parser.isSet(screenshot);
    const auto view = handey::standardViewFromString(parser.value(view_option).toStdString());
    if (!view) {
      std::cerr << "handey: --view: unknown view '" << parser.value(view_option).toStdString()
                << "'\n";
      return 2;
    }

    handey::MessageLog log;
    handey::WorkcellController workcell;
    log.follow(&workcell);
    QString load_error;
    QObject::connect(&workcell, &handey::WorkcellController::errorOccurred,
                     [&load_error](const QString& text) { load_error = text; });
    if (batch) {
      // Load before any window exists, so a bad scene exits without needing a display.
      if (!workcell.loadScene(scene_path)) {
        std::cerr << "handey: " << load_error.toStdString() << "\n";
        return 2;
      }
    }

    handey::MainWindow::Options options;
    options.persist_settings = !batch;
    // Autosave and the offer to restore a crashed session: the interactive workstation only.
    options.autosave = !batch;
    options.ask_before_closing = !batch;
    handey::MainWindow window(workcell, log, options);
    window.show();
    // What the options ask for once the scene is in: the task, a located part, a plan. The
    // plan runs in the background; `ready` is called when everything asked for is done.
    const auto stage = [&](const std::function<void()>& ready) {
      if (parser.isSet(task_option)) window.openTask(parser.value(task_option));
      if (parser.isSet(locate_option) && workcell.hasScene()) {
        if (auto* dock = window.findChild<QDockWidget*>("PerceptionDock")) dock->raise();
        if (window.perception().acquire(workcell.scene()))
          window.perception().locate(workcell.scene(), parser.value(locate_option));
      }
      if (parser.isSet(plan_option) && workcell.hasScene() && window.relations().stepCount() > 0) {
        handey::PlanController& plans = window.plans();
        QObject::connect(&plans, &handey::PlanController::planned, &window, [&plans, ready] {
          for (const handey::PlanMarker& m : plans.markers()) {
            if (m.kind == handey::PlanMarker::Kind::Grasp) {
              plans.seek(m.time);
              break;
            }
          }
          ready();
        });
        if (plans.plan(workcell.scene(), window.relations().toTask())) return;
      }
      ready();
    };
    if (batch) {
      window.showWorkcell();
      int exit_code = 0;
      QTimer::singleShot(300, &window, [&] {
        stage([&] {
          QTimer::singleShot(300, &window, [&] {
            window.view().setStandardView(*view);  // now that the view has its final size
            const QString file = parser.value(screenshot);
            if (!window.saveScreenshot(file)) {
              std::cerr << "handey: cannot write " << file.toStdString() << "\n";
              exit_code = 2;
            }
            app.exit(exit_code);
          });
        });
      });
      app.exec();
      return exit_code;
    }
    QTimer::singleShot(0, &window, [&window, &stage, scene_path, view] {
      window.openScene(scene_path);
      window.view().setStandardView(*view);
      stage([] {});
    });
    return app.exec();
  } catch (const std::exception& e) {
    std::cerr << "handey: " << e.what() << "\n";
    return 1;
  }
}
