// Fuzz target: the SRDF reader (the disabled collision pairs ArmModel::loadUrdf takes from
// UrdfOptions::srdf, which the scene's robot.srdf feeds), against the bundled PUMA's URDF with
// its <visual> and <collision> elements left out: the same links and joints, read in a
// fraction of the time (building the primitive shapes would be nine tenths of each run).

#include <fstream>
#include <sstream>
#include <string>

#include "core/robot/arm_model.hpp"
#include "tests/fuzz/fuzz_arm_checks.hpp"
#include "tests/fuzz/fuzz_support.hpp"

namespace {

std::string withoutElements(std::string text, const std::string& name) {
  const std::string open = "<" + name + ">", close = "</" + name + ">";
  for (std::size_t at = text.find(open); at != std::string::npos; at = text.find(open, at)) {
    const std::size_t end = text.find(close, at);
    if (end == std::string::npos) break;
    text.erase(at, end + close.size() - at);
  }
  return text;
}

const std::string& kinematicUrdf() {
  static const std::string path = [] {
    std::ifstream in(std::string(HANDEY_MODELS_DIR) + "/robots/puma560/puma560.urdf");
    std::ostringstream text;
    text << in.rdbuf();
    if (text.str().empty()) handey::fuzz::fail("fuzz_srdf", "cannot read the bundled URDF");
    return handey::fuzz::writeTemp(
        "kinematics.urdf", withoutElements(withoutElements(text.str(), "visual"), "collision"));
  }();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  UrdfOptions options;
  options.load_meshes = false;
  options.srdf = fuzz::writeTemp("robot.srdf", data, size);
  ArmModelPtr arm;
  if (!fuzz::readsOrRefuses("ArmModel::loadUrdf (SRDF)",
                            [&] { arm = ArmModel::loadUrdf(kinematicUrdf(), options); })) {
    return 0;
  }
  fuzz::checkArm(*arm);
  return 0;
}
