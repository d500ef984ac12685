#include "ui/render/offscreen_render.hpp"

#include <vtkPNGWriter.h>
#include <vtkRenderer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowToImageFilter.h>

#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "ui/render/scene_renderer.hpp"

namespace handey {

OffscreenRender::OffscreenRender(SceneRenderer& scene, int width, int height)
    : scene_(scene), window_(vtkSmartPointer<vtkRenderWindow>::New()) {
  window_->SetOffScreenRendering(1);
  window_->SetSize(width, height);
  window_->SetAlphaBitPlanes(1);  // depth peeling of translucent clutter
  window_->SetMultiSamples(0);
  window_->AddRenderer(scene_.renderer());
}

OffscreenRender::~OffscreenRender() {
  window_->RemoveRenderer(scene_.renderer());
  window_->Finalize();
}

vtkSmartPointer<vtkImageData> OffscreenRender::render() {
  scene_.renderer()->ResetCameraClippingRange();
  window_->Render();
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window_);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->Update();
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->DeepCopy(grab->GetOutput());
  return image;
}

void writePng(vtkImageData* image, const std::string& path) {
  vtkNew<vtkPNGWriter> writer;
  writer->WriteToMemoryOn();
  writer->SetInputData(image);
  writer->Write();
  vtkUnsignedCharArray* bytes = writer->GetResult();
  if (writer->GetErrorCode() != 0 || !bytes || bytes->GetNumberOfTuples() == 0) {
    throw InputError(path, "", "cannot encode the image as PNG");
  }
  writeFileAtomically(path, std::string(reinterpret_cast<const char*>(bytes->GetPointer(0)),
                                        static_cast<std::size_t>(bytes->GetNumberOfTuples())));
}

}  // namespace handey
