#pragma once
// The one QApplication of a UI test program, shared by its test files.

#include <errno.h>  // program_invocation_name (glibc)

#include <QApplication>
#include <QSurfaceFormat>

namespace handey::test {

/// Made at the first call, with the program's own name (Qt's default application name), and
/// never destroyed: destroying a QApplication during static destruction at exit crashes in
/// Qt's post routines. `format` becomes the default surface format first; a program with a
/// VTK view passes QVTKOpenGLNativeWidget::defaultFormat(), without which the view gets no
/// OpenGL context it can use. Later calls return the same application and ignore `format`.
inline QApplication& qtApp(const QSurfaceFormat& format = QSurfaceFormat::defaultFormat()) {
  static QApplication* app = [&format] {
    QSurfaceFormat::setDefaultFormat(format);
    static int argc = 1;
    static char* argv[] = {program_invocation_name, nullptr};
    return new QApplication(argc, argv);
  }();
  return *app;
}

}  // namespace handey::test
