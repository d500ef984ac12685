// Fuzz target: the URDF reader (ArmModel::loadUrdf through urdfdom), kinematics and primitive
// shapes only (load_meshes = false: a fuzzed URDF must not send assimp across the disk).

#include <string>

#include "core/robot/arm_model.hpp"
#include "tests/fuzz/fuzz_arm_checks.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  const std::string path = fuzz::writeTemp("robot.urdf", data, size);
  UrdfOptions options;
  options.load_meshes = false;
  ArmModelPtr arm;
  if (!fuzz::readsOrRefuses("ArmModel::loadUrdf",
                            [&] { arm = ArmModel::loadUrdf(path, options); })) {
    return 0;
  }
  fuzz::checkArm(*arm);
  return 0;
}
