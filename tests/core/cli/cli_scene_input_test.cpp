// Bad scene files through the CLI: each is refused with exit 2, a message naming the file
// and the field, and nothing on standard output.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/support/test_support.hpp"

namespace handey::test {
namespace {

// The bundled scene with one textual substitution, written into a temporary folder whose
// parts/ and robots/ link to the bundled ones, so that its relative paths still resolve.
std::string variant(const std::string& name, const std::string& from, const std::string& to) {
  std::ifstream in(modelPath("scenes/figure1.scene.json"));
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "the bundled scene no longer contains: " << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  const std::filesystem::path root = tempDir();
  std::filesystem::create_directories(root / "scenes");
  for (const char* dir : {"parts", "robots"}) {
    std::filesystem::create_directory_symlink(modelPath(dir), root / dir);
  }
  const std::string path = (root / "scenes" / (name + ".scene.json")).string();
  std::ofstream(path) << text;
  return path;
}

struct BadScene {
  const char* name;
  const char* from;
  const char* to;
  const char* field;  ///< must appear in the message
};

class CliBadScene : public ::testing::TestWithParam<BadScene> {};

TEST_P(CliBadScene, IsRefusedNamingFileAndField) {
  const BadScene& bad = GetParam();
  const std::string path = variant(bad.name, bad.from, bad.to);
  const CliResult r = runCli("info --scene '" + path + "'");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find(bad.name), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(bad.field), std::string::npos) << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Catalogue, CliBadScene,
    ::testing::Values(
        BadScene{"malformed", "\"bodies\": [", "\"bodies\": [}", "line"},
        BadScene{"unknown_key", "\"name\": \"table\"", "\"name\": \"table\", \"colour\": 1",
                 "colour"},
        BadScene{"missing_mesh", "../parts/part_a.stl", "../parts/no_such_part.stl",
                 "no_such_part.stl"},
        BadScene{"infinite_pose", "[0.375, 0.0, -0.025]", "[0.375, 1e999, -0.025]", "1e999"},
        BadScene{"duplicate_body", "\"name\": \"ceiling\"", "\"name\": \"table\"", "table"},
        BadScene{"unknown_role", "\"role\": \"clutter\"", "\"role\": \"debris\"", "debris"}),
    [](const ::testing::TestParamInfo<BadScene>& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace handey::test
