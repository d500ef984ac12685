// Limits against hostile arm descriptions (urdf_limits.hpp): a URDF or SRDF above the size
// limit is refused before it is read. The big files are sparse (truncate), so the test is quick
// and takes no disk.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/common/error.hpp"
#include "core/robot/arm_model.hpp"
#include "core/robot/urdf_limits.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// The bundled PUMA's URDF padded with a hole up to `size` bytes (zeros on reading).
std::string paddedCopy(const std::string& name, std::uintmax_t size) {
  const std::string path = test::tempDir() + "/" + name;
  std::filesystem::copy_file(test::modelPath("robots/puma560/puma560.urdf"), path);
  EXPECT_EQ(::truncate(path.c_str(), static_cast<off_t>(size)), 0) << path;
  return path;
}

TEST(UrdfLimits, UrdfAboveTheSizeLimitIsRefusedBeforeItIsRead) {
  const std::string path = paddedCopy("big.urdf", kMaxUrdfBytes + 1);
  test::expectError([&] { ArmModel::loadUrdf(path); }, path, "",
                    "is 16777217 bytes, more than the limit of 16777216 for a URDF file");
}

TEST(UrdfLimits, UrdfAtTheLimitIsRead) {
  // The hole reads as NUL characters, which end the XML text: the arm loads as before.
  const std::string path = paddedCopy("padded.urdf", kMaxUrdfBytes);
  const auto arm = ArmModel::loadUrdf(path);
  EXPECT_EQ(arm->dof(), 6);
}

TEST(UrdfLimits, SrdfAboveTheSizeLimitIsRefused) {
  const std::string srdf = paddedCopy("big.srdf", kMaxUrdfBytes + 1);
  UrdfOptions options;
  options.srdf = srdf;
  try {
    ArmModel::loadUrdf(test::modelPath("robots/puma560/puma560.urdf"), options);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(srdf), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("more than the limit of 16777216 for an SRDF file"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace handey
