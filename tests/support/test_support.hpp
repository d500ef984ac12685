#pragma once
// Helpers shared by the tests: where the models and external data are, and running the CLI.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <functional>
#include <string>

#include "core/common/pose.hpp"
#include "core/world/scene.hpp"

namespace handey::test {

/// Absolute path of a file under models/.
std::string modelPath(const std::string& relative);
/// Absolute path under ../shared/data, or "" when that folder (or the file) is absent.
std::string sharedDataPath(const std::string& relative);
/// A fresh empty temporary folder, removed at process exit.
std::string tempDir();
/// How many times longer than in a plain build the planners' time limits in tests are:
/// HANDEY_TEST_TIME_SCALE (a number >= 1; scripts/test-sanitize.sh sets it, the sanitized code
/// being several times slower), 1 when unset. A test whose outcome depends on a limit being
/// long enough scales that limit.
double timeScale();

struct CliResult {
  int exit_code = -1;
  std::string out;  ///< standard output
  std::string err;  ///< standard error
};
/// Runs handey-cli with the given arguments (shell-quoted here) and captures its output;
/// with `timeout_s`, under timeout(1): a hang ends with exit code 124 instead of a stuck test.
CliResult runCli(const std::string& args, int timeout_s = 0);

/// Writes `text` to `path` readable by its owner alone (mode 0600), as a robot link's token
/// file must be; returns the path.
std::string writePrivateFile(const std::string& path, const std::string& text);

/// Runs `action` and expects a handey::InputError naming `file` and `field`, with `text` in
/// its message.
void expectError(const std::function<void()>& action, const std::string& file,
                 const std::string& field, const std::string& text);

/// A pose that only translates.
Pose translation(double x, double y, double z);
/// Adds a centred box body of full size `size` at `pose` (world) to the scene.
void addBox(Scene& scene, const std::string& name, BodyRole role, const Eigen::Vector3d& size,
            const Pose& pose);

}  // namespace handey::test

/// Skips the current test with a clear message when ../shared/data/<relative> is absent;
/// otherwise stores its absolute path in `var`.
#define HANDEY_SHARED_DATA_OR_SKIP(var, relative)                   \
  const std::string var = ::handey::test::sharedDataPath(relative); \
  if (var.empty()) {                                                \
    GTEST_SKIP() << "external data ../shared/data/" << (relative)   \
                 << " is absent on this machine; skipping";         \
  }
