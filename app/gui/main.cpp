// handey: the workstation window. Wiring only: options, the controllers, the main window.

#include <QVTKOpenGLNativeWidget.h>

#include <QApplication>
#include <QCommandLineParser>
#include <QFileInfo>
#include <QSurfaceFormat>
#include <QTimer>
#include <exception>
#include <iostream>

#include "ui/controllers/message_log.hpp"
#include "ui/controllers/resource_paths.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/render/scene_renderer.hpp"
#include "ui/widgets/main_window.hpp"
#include "ui/widgets/workcell_view.hpp"

int main(int argc, char** argv) {
  try {
    QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
    QApplication app(argc, argv);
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

    handey::MainWindow window(workcell, log, {/*persist_settings=*/!batch});
    window.show();
    if (batch) {
      window.showWorkcell();
      int exit_code = 0;
      QTimer::singleShot(300, &window, [&] {
        window.view().setStandardView(*view);  // now that the view has its final size
        const QString file = parser.value(screenshot);
        if (!window.saveScreenshot(file)) {
          std::cerr << "handey: cannot write " << file.toStdString() << "\n";
          exit_code = 2;
        }
        app.exit(exit_code);
      });
      app.exec();
      return exit_code;
    }
    QTimer::singleShot(0, &window, [&window, scene_path, view] {
      window.openScene(scene_path);
      window.view().setStandardView(*view);
    });
    return app.exec();
  } catch (const std::exception& e) {
    std::cerr << "handey: " << e.what() << "\n";
    return 1;
  }
}
