// handey-cli calibrate-range and calibrate-sensor end to end: measurements simulated with
// known errors, the commands must recover them.

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey::test {
namespace {

using nlohmann::json;

// A scene that is only a large slab (top at z = 0) under a range finder looking down from
// `height`, tilted a little so that ranges vary across the image.
std::string slabScene(const std::string& dir, double height, int index) {
  const std::string path = dir + "/slab" + std::to_string(index) + ".scene.json";
  std::ofstream(path) << R"({"format": "handey-scene/1",
    "robot": {"urdf": ")"
                      << modelPath("robots/puma560/puma560.urdf") << R"(",
              "base_pose": {"xyz": [-3, 0, 0.5], "rpy": [0, 0, 0]}, "tool_link": "tool0",
              "home": [0, 1.5707963267948966, -1.5707963267948966, 0, 0, 0]},
    "gripper": {"mount_pose": {"xyz": [0, 0, 0], "rpy": [0, 0, 0]}, "opening": [0, 0.08],
                "finger": {"size": [0.02, 0.012, 0.06]}, "cross_piece": {"size": [0.03, 0.12, 0.02]},
                "force_sensor": {"size": [0.06, 0.06, 0.03]}},
    "range_finder": {"pose": {"xyz": [0, 0, )"
                      << height << R"(], "rpy": [3.0, 0.15, 0]},
                     "width": 160, "height": 120, "fx": 130, "fy": 130, "cx": 79.5, "cy": 59.5,
                     "min_range": 0.3, "max_range": 3.0, "noise_sigma": 0},
    "v_area": {"min": [-0.2, -0.2, 0], "max": [0.2, 0.2, 0.2]},
    "regrasp_area": {"min": [-0.2, -0.2, 0], "max": [0.2, 0.2, 0.2]},
    "bodies": [{"name": "slab", "role": "obstacle", "shape": {"box": [10, 10, 0.1]},
                "pose": {"xyz": [0, 0, -0.05], "rpy": [0, 0, 0]}}]})";
  return path;
}

TEST(CliCalibrate, RangeRecoversAKnownNonLinearityAndScale) {
  const std::string dir = tempDir();
  json input = {{"maps", json::array()}};
  int index = 0;
  for (double height : {0.8, 1.4, 2.2}) {
    const std::string scene = slabScene(dir, height, index);
    const std::string png = "m" + std::to_string(index) + ".png";
    const std::string cam = "m" + std::to_string(index) + ".json";
    const CliResult r =
        runCli("render-depth --scene '" + scene + "' --out '" + dir + "/" + png + "' --camera '" +
               dir + "/" + cam + "' --nonlinearity 0.02 --scale-error 0.01");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    input["maps"].push_back(
        {{"depth", png}, {"camera", cam}, {"plane", {{"normal", {0, 0, 1}}, {"offset", 0.0}}}});
    ++index;
  }
  std::ofstream(dir + "/cal.json") << input.dump();
  const CliResult r = runCli("calibrate-range --input '" + dir + "/cal.json'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json c = json::parse(r.out);
  // The PNG stores depth in 0.1 mm steps: that quantisation bounds the recovery.
  EXPECT_NEAR(c["nonlinearity"].get<double>(), 0.02, 1e-3);
  EXPECT_NEAR(c["scale_error"].get<double>(), 0.01, 1e-3);
  EXPECT_LT(c["rms_after"].get<double>(), 1e-4);
  EXPECT_GT(c["rms_before"].get<double>(), 1e-3);
}

TEST(CliCalibrate, SensorPoseFromATargetOnTheTool) {
  const std::string scene_path = modelPath("scenes/figure1.scene.json");
  const Scene scene = loadScene(scene_path);
  const ArmModelPtr arm = loadSceneArm(scene, false);
  const Pose camera = scene.range_finder.pose;
  const Eigen::Vector3d target(0.0, 0.0, 0.12);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> jitter(-0.4, 0.4);
  json input = {{"target_in_tool", {target.x(), target.y(), target.z()}},
                {"samples", json::array()}};
  for (int i = 0; i < 6; ++i) {
    Eigen::VectorXd q(6);
    q << jitter(rng), 0.6 + jitter(rng), -2.4 + jitter(rng), jitter(rng), -0.5 + jitter(rng),
        jitter(rng);
    const Eigen::Vector3d in_camera = camera.inverse() * (arm->toolPose(q) * target);
    input["samples"].push_back({{"q", std::vector<double>(q.data(), q.data() + 6)},
                                {"camera", {in_camera.x(), in_camera.y(), in_camera.z()}}});
  }
  const std::string path = tempDir() + "/sensor.json";
  std::ofstream(path) << input.dump(2);
  const CliResult r =
      runCli("calibrate-sensor --scene '" + scene_path + "' --input '" + path + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json c = json::parse(r.out);
  EXPECT_LT(c["translation_change"].get<double>(), 1e-9);
  EXPECT_LT(c["rotation_change"].get<double>(), 1e-9);
  EXPECT_LT(c["rms"].get<double>(), 1e-9);
}

TEST(CliCalibrate, TooFewSamplesAndUnknownKeysAreBadInput) {
  const std::string path = tempDir() + "/few.json";
  std::ofstream(path) << R"({"target_in_tool": [0, 0, 0.1], "samples": [
      {"q": [0, 1, -2, 0, 0, 0], "camera": [0, 0, 1]}, {"q": [0, 1, -2, 0, 0.1, 0], "camera": [0, 0.1, 1]}]})";
  const CliResult few = runCli("calibrate-sensor --scene '" +
                               modelPath("scenes/figure1.scene.json") + "' --input '" + path + "'");
  EXPECT_EQ(few.exit_code, 2) << few.err;
  const std::string typo = tempDir() + "/typo.json";
  std::ofstream(typo) << R"({"maps": [], "mpas": []})";
  const CliResult bad = runCli("calibrate-range --input '" + typo + "'");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("mpas"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace handey::test
