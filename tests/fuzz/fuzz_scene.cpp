// Fuzz target: the scene reader (parseScene, "handey-scene/1"). Relative paths resolve against
// models/scenes, so the bundled scenes used as seeds find their URDF and meshes. A scene that
// reads must also write (sceneToJson) and read back.

#include <filesystem>
#include <string>

#include "core/world/scene_file.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  static const std::string folder = std::string(HANDEY_MODELS_DIR) + "/scenes";
  static const std::string path = folder + "/fuzz-input.scene.json";
  const std::string text = fuzz::asText(data, size);
  Scene scene;
  if (!fuzz::readsOrRefuses("parseScene", [&] { scene = parseScene(text, path); })) return 0;
  std::string written;
  fuzz::mustSucceed("sceneToJson of a scene that was read",
                    [&] { written = sceneToJson(scene, folder); });
  fuzz::mustSucceed("parseScene of what sceneToJson wrote", [&] { parseScene(written, path); });
  return 0;
}
