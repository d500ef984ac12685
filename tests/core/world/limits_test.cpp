// Limits against hostile scene files (scene_limits.hpp): a range finder whose image would be
// larger than the limit is refused when the scene is read, before anything allocates a map of
// that size.

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"
#include "core/world/scene_limits.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// The bundled scene with the range finder's image size replaced, parsed as if it were the
// bundled file (so its relative paths resolve).
Scene withImageSize(int width, int height) {
  const std::string path = test::modelPath("scenes/figure1.scene.json");
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const std::string from = "\"width\": 640,\n    \"height\": 480,";
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "the bundled scene no longer contains: " << from;
  if (at != std::string::npos) {
    text.replace(at, from.size(),
                 "\"width\": " + std::to_string(width) +
                     ",\n    \"height\": " + std::to_string(height) + ",");
  }
  return parseScene(text, path);
}

TEST(SceneLimits, RangeFinderImageAboveTheLimitIsRefused) {
  static_assert(kMaxRangeFinderPixels == 4096u * 4096u);
  test::expectError([] { withImageSize(4097, 4096); }, test::modelPath("scenes/figure1.scene.json"),
                    "range_finder.width",
                    "width x height = 4097 x 4096 pixels, more than the limit of 16777216");
  // Both factors fit an int, their product does not.
  test::expectError([] { withImageSize(100000, 100000); },
                    test::modelPath("scenes/figure1.scene.json"), "range_finder.width",
                    "100000 x 100000");
}

TEST(SceneLimits, RangeFinderImageAtTheLimitIsRead) {
  const Scene scene = withImageSize(4096, 4096);
  EXPECT_EQ(scene.range_finder.width, 4096);
  EXPECT_EQ(scene.range_finder.height, 4096);
}

}  // namespace
}  // namespace handey
