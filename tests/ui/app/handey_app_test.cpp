// The real `handey` program: --screenshot writes a real picture of the workcell window, a
// bad scene exits 2 naming the file, --help prints the usage.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPointData.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "tests/support/test_support.hpp"

namespace handey {
namespace {

struct AppRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs handey with `args` (already shell-quoted) and an optional environment prefix.
AppRun runHandey(const std::string& args, const std::string& env = "") {
  const std::string dir = test::tempDir();
  const std::string command = env + " '" + HANDEY_GUI_PATH + "' " + args + " >'" + dir +
                              "/out' 2>'" + dir + "/err' </dev/null";
  const int status = std::system(command.c_str());
  AppRun run;
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.out = slurp(dir + "/out");
  run.err = slurp(dir + "/err");
  return run;
}

TEST(HandeyAppTest, ScreenshotOfTheFigure1WindowIsARealPicture) {
  if (!std::getenv("DISPLAY") || !*std::getenv("DISPLAY")) {
    GTEST_SKIP() << "no X display (DISPLAY unset): run under xvfb-run";
  }
  const std::string png = test::tempDir() + "/window.png";
  const AppRun run = runHandey("--screenshot '" + png + "' '" +
                               test::modelPath("scenes/figure1.scene.json") + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  ASSERT_TRUE(std::filesystem::exists(png));
  EXPECT_GT(std::filesystem::file_size(png), 20000u);

  vtkNew<vtkPNGReader> reader;
  reader->SetFileName(png.c_str());
  reader->Update();
  vtkImageData* image = reader->GetOutput();
  int dims[3];
  image->GetDimensions(dims);
  EXPECT_GE(dims[0], 640);
  EXPECT_GE(dims[1], 480);
  // A picture, not a blank or a single-colour GL surface: wide spread in every channel.
  vtkDataArray* scalars = image->GetPointData()->GetScalars();
  ASSERT_NE(scalars, nullptr);
  for (int c = 0; c < std::min(3, scalars->GetNumberOfComponents()); ++c) {
    double range[2];
    scalars->GetRange(range, c);
    EXPECT_GT(range[1] - range[0], 120) << "channel " << c;
  }
  // The 3-D view in the middle is not uniform: sample a row through it.
  std::set<int> colours;
  const int y = dims[1] / 2;
  for (int x = 0; x < dims[0]; x += 3) {
    const auto* p = static_cast<const unsigned char*>(image->GetScalarPointer(x, y, 0));
    colours.insert((p[0] << 16) | (p[1] << 8) | p[2]);
  }
  EXPECT_GT(colours.size(), 20u);
}

TEST(HandeyAppTest, MissingSceneExitsTwoNamingTheFileWithoutAWindow) {
  const std::string missing = test::tempDir() + "/missing.scene.json";
  const std::string png = test::tempDir() + "/never.png";
  // No display needed: the scene is loaded before any window is made.
  const AppRun run =
      runHandey("--screenshot '" + png + "' '" + missing + "'", "QT_QPA_PLATFORM=offscreen");
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_NE(run.err.find("missing.scene.json"), std::string::npos) << run.err;
  EXPECT_FALSE(std::filesystem::exists(png));
}

TEST(HandeyAppTest, HelpPrintsTheUsage) {
  const AppRun run = runHandey("--help", "QT_QPA_PLATFORM=offscreen");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.out.find("--screenshot"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("SCENE"), std::string::npos) << run.out;
}

}  // namespace
}  // namespace handey
