#include "tests/support/test_support.hpp"

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/common/error.hpp"

namespace fs = std::filesystem;

namespace handey::test {

std::string modelPath(const std::string& relative) {
  return (fs::path(HANDEY_MODELS_DIR) / relative).string();
}

std::string sharedDataPath(const std::string& relative) {
  const fs::path p = fs::path(HANDEY_SHARED_DATA_DIR) / relative;
  std::error_code ec;
  if (!fs::exists(p, ec)) return "";
  return fs::canonical(p, ec).string();
}

namespace {
struct TempRoot {
  fs::path path;
  TempRoot() {
    std::string tmpl = (fs::temp_directory_path() / "handey-test-XXXXXX").string();
    if (char* made = ::mkdtemp(tmpl.data())) path = made;
  }
  ~TempRoot() {
    std::error_code ec;
    if (!path.empty()) fs::remove_all(path, ec);
  }
};
}  // namespace

std::string tempDir() {
  static TempRoot root;
  static int counter = 0;
  const fs::path dir = root.path / ("t" + std::to_string(counter++));
  fs::create_directories(dir);
  return dir.string();
}

double timeScale() {
  const char* text = std::getenv("HANDEY_TEST_TIME_SCALE");
  if (text == nullptr || *text == '\0') return 1.0;
  char* end = nullptr;
  const double scale = std::strtod(text, &end);
  if (*end != '\0' || !(scale >= 1.0) || !std::isfinite(scale)) {
    ADD_FAILURE() << "HANDEY_TEST_TIME_SCALE='" << text << "' is not a number >= 1";
    return 1.0;
  }
  return scale;
}

std::string writePrivateFile(const std::string& path, const std::string& text) {
  { std::ofstream(path, std::ios::trunc) << text; }
  std::filesystem::permissions(
      path, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write,
      std::filesystem::perm_options::replace);
  return path;
}

CliResult runCli(const std::string& args, int timeout_s) {
  const std::string dir = tempDir();
  const std::string out_file = dir + "/stdout";
  const std::string err_file = dir + "/stderr";
  const std::string bound = timeout_s > 0 ? "timeout " + std::to_string(timeout_s) + " " : "";
  const std::string command = bound + "'" + HANDEY_CLI_PATH + "' " + args + " >'" + out_file +
                              "' 2>'" + err_file + "' </dev/null";
  const int status = std::system(command.c_str());
  CliResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  auto slurp = [](const std::string& path) {
    std::ifstream in(path);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  result.out = slurp(out_file);
  result.err = slurp(err_file);
  return result;
}

void expectError(const std::function<void()>& action, const std::string& file,
                 const std::string& field, const std::string& text) {
  try {
    action();
    ADD_FAILURE() << "no InputError thrown (expected one about '" << text << "')";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file) << e.what();
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos)
        << "message '" << e.what() << "' lacks '" << text << "'";
  }
}

Pose translation(double x, double y, double z) {
  Pose pose = Pose::Identity();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

void addBox(Scene& scene, const std::string& name, BodyRole role, const Eigen::Vector3d& size,
            const Pose& pose) {
  Body body;
  body.name = name;
  body.role = role;
  body.shape.kind = Shape::Kind::Box;
  body.shape.box = size;
  body.pose = pose;
  scene.addBody(body);
}

}  // namespace handey::test
