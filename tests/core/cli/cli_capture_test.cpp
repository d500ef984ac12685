// Captures without a world frame on the command line: a cloud saved by another program (here
// the simulated Figure-1 map written as a PCD, its camera at the origin) is segmented into the
// table and the objects on it, and A and B are located in the frame built on the table, where
// they lie as far apart as in the scene; the same cloud in the scene's frame (--frame scene)
// gives the scene's poses. A cloud with no plane is bad input naming the file.

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "core/perception/depth_io.hpp"
#include "tests/support/test_support.hpp"

namespace handey::test {
namespace {

using nlohmann::json;

// An organized ASCII PCD of the map's points in the camera's own frame (as a Kinect driver
// saves them: no world frame), NaN where there is no return.
void writeCameraPcd(const DepthMap& map, const std::string& path) {
  std::ofstream out(path);
  out << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH "
      << map.width() << "\nHEIGHT " << map.height() << "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS "
      << map.width() * map.height() << "\nDATA ascii\n";
  out.precision(7);
  for (int v = 0; v < map.height(); ++v) {
    for (int u = 0; u < map.width(); ++u) {
      if (!map.valid(u, v)) {
        out << "nan nan nan\n";
        continue;
      }
      const Eigen::Vector3d p = map.pointCamera(u, v);
      out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
    }
  }
}

Eigen::Vector3d xyz(const json& pose) {
  return {pose["xyz"][0].get<double>(), pose["xyz"][1].get<double>(), pose["xyz"][2].get<double>()};
}

class CliCapture : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(tempDir());
    scene_ = new std::string(modelPath("scenes/figure1.scene.json"));
    ASSERT_EQ(runCli("render-depth --scene '" + *scene_ + "' --out '" + *dir_ +
                     "/d.png' --camera '" + *dir_ + "/c.json' --seed 4")
                  .exit_code,
              0);
    writeCameraPcd(readDepthPng(*dir_ + "/d.png", *dir_ + "/c.json"), *dir_ + "/capture.pcd");
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete scene_;
  }
  static std::string* dir_;
  static std::string* scene_;
};
std::string* CliCapture::dir_ = nullptr;
std::string* CliCapture::scene_ = nullptr;

TEST_F(CliCapture, SegmentFindsTheTableAndTheObjectsOnIt) {
  const CliResult r = runCli("segment --cloud '" + *dir_ + "/capture.pcd'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_LT(j["plane"]["rms"].get<double>(), 0.003);
  EXPECT_EQ(j["world_frame"]["from"], "support plane");
  // The camera is 1.1 m above the table in the scene (the range finder's height).
  EXPECT_NEAR(xyz(j["world_frame"]["camera_pose"]).z(), 1.1, 0.005);
  ASSERT_GE(j["objects"].size(), 2u) << "A and B at least";
  for (const json& o : j["objects"]) {
    EXPECT_GE(o["box_min"][2].get<double>(), -0.01);
    EXPECT_GT(o["box_max"][2].get<double>(), o["box_min"][2].get<double>());
  }
}

TEST_F(CliCapture, PartsAreLocatedInTheTableFrameAsTheySitInTheScene) {
  const std::string base = "locate --scene '" + *scene_ + "' --cloud '" + *dir_ + "/capture.pcd'";
  const CliResult a = runCli(base + " --part A --resting");
  const CliResult b = runCli(base + " --part B --resting");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const json ja = json::parse(a.out), jb = json::parse(b.out);
  EXPECT_EQ(ja["world_frame"]["from"], "support plane");
  const Eigen::Vector3d pa = xyz(ja["pose_world"]), pb = xyz(jb["pose_world"]);
  // On the table (their frames' origins are at their bottoms in the Figure-1 models) ...
  EXPECT_NEAR(pa.z(), 0.0, 0.004);
  // ... and as far apart as the scene has them.
  std::ifstream in(*scene_);
  const json scene = json::parse(in);
  Eigen::Vector3d sa = Eigen::Vector3d::Zero(), sb = Eigen::Vector3d::Zero();
  for (const json& body : scene["bodies"]) {
    if (body["name"] == "A") sa = xyz(body["pose"]);
    if (body["name"] == "B") sb = xyz(body["pose"]);
  }
  EXPECT_NEAR((pa - pb).norm(), (sa - sb).norm(), 0.004);

  // The same cloud taken as the scene's range finder's: the scene's own poses.
  const CliResult scene_frame = runCli(base + " --part A --frame scene");
  ASSERT_EQ(scene_frame.exit_code, 0) << scene_frame.err;
  const json js = json::parse(scene_frame.out);
  EXPECT_EQ(js["world_frame"]["from"], "scene");
  EXPECT_LT((xyz(js["pose_world"]) - sa).norm(), 0.004);
  // The camera's own frame has no V-area.
  const CliResult camera = runCli(base + " --part A --frame camera");
  EXPECT_EQ(camera.exit_code, 2);
  EXPECT_NE(camera.err.find("--no-region"), std::string::npos) << camera.err;
}

// The map's own noise is measured and used (the scene's figure is the prior); a map whose
// table is out of place (a 2 % depth-scale error: 2 cm at 1.1 m) is named by locate and
// refused by plan (exit 1, stage sense, the discrepancy in millimetres).
TEST_F(CliCapture, TheMapsNoiseIsMeasuredAndAMiscalibratedMapIsNamedAndRefused) {
  const std::string locate = "locate --scene '" + *scene_ + "' --part A --depth '" + *dir_ +
                             "/d.png' --camera '" + *dir_ + "/c.json'";
  const CliResult ok = runCli(locate);
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const json j = json::parse(ok.out);
  EXPECT_TRUE(j["noise"]["estimated"].get<bool>());
  EXPECT_NEAR(j["noise"]["sigma"].get<double>(), 0.0005, 0.0002);  // the scene's 0.5 mm
  EXPECT_FALSE(j["calibration"]["warning"].get<bool>());

  ASSERT_EQ(runCli("render-depth --scene '" + *scene_ + "' --out '" + *dir_ +
                   "/far.png' --camera '" + *dir_ + "/far.json' --scale-error 0.02")
                .exit_code,
            0);
  const CliResult far = runCli("locate --scene '" + *scene_ + "' --part A --depth '" + *dir_ +
                               "/far.png' --camera '" + *dir_ + "/far.json'");
  const json jf = json::parse(far.out);
  EXPECT_TRUE(jf["calibration"]["warning"].get<bool>());
  EXPECT_NEAR(jf["calibration"]["table_offset"].get<double>(), -0.022, 0.006);
  EXPECT_NE(far.err.find("calibration"), std::string::npos) << far.err;
  const CliResult plan =
      runCli("plan --scene '" + *scene_ + "' --task '" + modelPath("tasks/figure1.task.json") +
             "' --depth '" + *dir_ + "/far.png' --camera '" + *dir_ + "/far.json'");
  EXPECT_EQ(plan.exit_code, 1);
  const json jp = json::parse(plan.out);
  EXPECT_EQ(jp["failure"]["stage"], "sense");
  EXPECT_NE(jp["failure"]["reason"].get<std::string>().find("mm below"), std::string::npos)
      << jp["failure"]["reason"];
}

TEST_F(CliCapture, ACloudWithoutAPlaneIsBadInputNamingTheFile) {
  const std::string path = *dir_ + "/scattered.pcd";
  {
    std::ofstream out(path);
    out << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
           "WIDTH 40\nHEIGHT 30\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1200\nDATA ascii\n";
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> depth(0.5, 2.5);
    for (int v = 0; v < 30; ++v) {
      for (int u = 0; u < 40; ++u) {
        const double z = depth(rng);
        out << (u - 19.5) * z / 40.0 << ' ' << (v - 14.5) * z / 40.0 << ' ' << z << '\n';
      }
    }
  }
  const CliResult seg = runCli("segment --cloud '" + path + "'");
  EXPECT_EQ(seg.exit_code, 2);
  EXPECT_NE(seg.err.find(path), std::string::npos) << seg.err;
  EXPECT_NE(seg.err.find("no support plane"), std::string::npos) << seg.err;
  const CliResult loc =
      runCli("locate --scene '" + *scene_ + "' --part A --cloud '" + path + "' --resting");
  EXPECT_EQ(loc.exit_code, 2);
  EXPECT_NE(loc.err.find("support plane"), std::string::npos) << loc.err;
}

}  // namespace
}  // namespace handey::test
