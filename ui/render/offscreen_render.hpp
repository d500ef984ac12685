#pragma once
// Renders a SceneRenderer into an off-screen OpenGL window of a fixed size, without any
// widget: for --screenshot, image tests and picking tests.

#include <vtkImageData.h>
#include <vtkRenderWindow.h>
#include <vtkSmartPointer.h>

#include <string>

namespace handey {

class SceneRenderer;

class OffscreenRender {
 public:
  /// Adds the scene's renderer to a new off-screen window (the renderer must not be in
  /// another window meanwhile); removes it again on destruction.
  OffscreenRender(SceneRenderer& scene, int width, int height);
  ~OffscreenRender();
  OffscreenRender(const OffscreenRender&) = delete;
  OffscreenRender& operator=(const OffscreenRender&) = delete;

  vtkRenderWindow* window() const { return window_; }
  /// Renders and returns the RGB image (row 0 at the bottom, as VTK stores it).
  vtkSmartPointer<vtkImageData> render();

 private:
  SceneRenderer& scene_;
  vtkSmartPointer<vtkRenderWindow> window_;
};

/// Writes an image as PNG; throws InputError naming the file when it cannot be written.
void writePng(vtkImageData* image, const std::string& path);

}  // namespace handey
