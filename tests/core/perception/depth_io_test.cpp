// Depth-map files: 16-bit PNG + BOP camera JSON round trip, PCD reading (ascii, binary,
// binary_compressed; the real PCL and mOSD captures) and one test per kind of bad input.

#include "core/perception/depth_io.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

#include "core/common/error.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

std::string readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

using test::expectError;

CameraModel smallCamera() {
  CameraModel c;
  c.width = 64;
  c.height = 48;
  c.fx = 80.5;
  c.fy = 81.25;
  c.cx = 31.75;
  c.cy = 23.5;
  c.min_range = 0.25;
  c.max_range = 4.5;
  c.pose = poseFromXyzRpy({0.4, -0.3, 1.7}, {2.9, 0.2, -1.1});
  return c;
}

DepthMap syntheticMap() {
  DepthMap map(smallCamera());
  for (int v = 0; v < map.height(); ++v) {
    for (int u = 0; u < map.width(); ++u) {
      // Holes on a sparse lattice, otherwise a smooth surface between 0.5 and 2.5 m.
      map.at(u, v) = (u % 7 == 3 && v % 5 == 1)
                         ? 0.0f
                         : static_cast<float>(1.5 + 0.9 * std::sin(0.21 * u) * std::cos(0.17 * v) +
                                              0.0001234 * u);
    }
  }
  return map;
}

// ---- a minimal PNG writer (stored deflate blocks), so the tests can make 8-bit images
// without OpenCV (which core links privately).

uint32_t crc32(const std::string& data) {
  uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char c : data) {
    crc ^= c;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xFFFFFFFFu;
}

void putBe32(std::string& s, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) s.push_back(static_cast<char>((v >> shift) & 0xFF));
}

void pngChunk(std::string& png, const std::string& type, const std::string& data) {
  putBe32(png, static_cast<uint32_t>(data.size()));
  const std::string body = type + data;
  png += body;
  putBe32(png, crc32(body));
}

// Grey PNG of `bit_depth` 8 or 16; `value(u, v)` gives the sample.
std::string grayPng(int width, int height, int bit_depth,
                    const std::function<uint16_t(int, int)>& value) {
  std::string raw;
  for (int v = 0; v < height; ++v) {
    raw.push_back('\0');  // filter: none
    for (int u = 0; u < width; ++u) {
      const uint16_t s = value(u, v);
      if (bit_depth == 16) raw.push_back(static_cast<char>(s >> 8));
      raw.push_back(static_cast<char>(s & 0xFF));
    }
  }
  std::string z = "\x78\x01";
  uint32_t a = 1, b = 0;
  for (unsigned char c : raw) a = (a + c) % 65521, b = (b + a) % 65521;
  for (std::size_t pos = 0; pos == 0 || pos < raw.size(); pos += 65535) {
    const std::size_t len = std::min<std::size_t>(65535, raw.size() - pos);
    z.push_back(pos + len >= raw.size() ? '\x01' : '\x00');
    z.push_back(static_cast<char>(len & 0xFF));
    z.push_back(static_cast<char>(len >> 8));
    z.push_back(static_cast<char>(~len & 0xFF));
    z.push_back(static_cast<char>((~len >> 8) & 0xFF));
    z += raw.substr(pos, len);
  }
  putBe32(z, (b << 16) | a);
  std::string png = "\x89PNG\r\n\x1a\n";
  std::string ihdr;
  putBe32(ihdr, static_cast<uint32_t>(width));
  putBe32(ihdr, static_cast<uint32_t>(height));
  ihdr += std::string{static_cast<char>(bit_depth), 0, 0, 0, 0};
  pngChunk(png, "IHDR", ihdr);
  pngChunk(png, "IDAT", z);
  pngChunk(png, "IEND", "");
  return png;
}

std::string cameraJson(int width, int height, bool with_k = true) {
  std::ostringstream j;
  j << "{";
  if (with_k)
    j << "\"cam_K\": [500, 0, " << width / 2 << ", 0, 500, " << height / 2 << ", 0, 0, 1], ";
  j << "\"depth_scale\": 1.0, \"cam_R_w2c\": [1,0,0, 0,1,0, 0,0,1], \"cam_t_w2c\": [0, 0, 0], "
    << "\"width\": " << width << ", \"height\": " << height << "}\n";
  return j.str();
}

// ---- tiny 4x3 organized PCDs with extra fields, written by the test.

constexpr int kPcdWidth = 4, kPcdHeight = 3;
constexpr double kPcdFx = 500.0, kPcdFy = 510.0, kPcdCx = 1.5, kPcdCy = 1.25;

struct TinyPoint {
  uint16_t label;
  float x, y, z;
  std::array<float, 3> normal;
};

std::vector<TinyPoint> tinyPoints() {
  std::vector<TinyPoint> pts;
  for (int v = 0; v < kPcdHeight; ++v) {
    for (int u = 0; u < kPcdWidth; ++u) {
      const double z = 0.8 + 0.05 * u + 0.03 * v;
      TinyPoint p{static_cast<uint16_t>(u + 10 * v),
                  static_cast<float>((u - kPcdCx) * z / kPcdFx),
                  static_cast<float>((v - kPcdCy) * z / kPcdFy),
                  static_cast<float>(z),
                  {0.1f, 0.2f, 0.3f}};
      if (u == 2 && v == 1) p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
      pts.push_back(p);
    }
  }
  return pts;
}

std::string tinyHeader(const std::string& data) {
  return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
         "FIELDS label x y z normal\nSIZE 2 4 4 4 4\nTYPE U F F F F\nCOUNT 1 1 1 1 3\n"
         "WIDTH 4\nHEIGHT 3\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 12\nDATA " +
         data + "\n";
}

std::string tinyAsciiPcd() {
  std::ostringstream s;
  s.precision(9);
  s << tinyHeader("ascii");
  for (const auto& p : tinyPoints()) {
    s << p.label << ' ' << p.x << ' ' << p.y << ' ' << p.z << ' ' << p.normal[0] << ' '
      << p.normal[1] << ' ' << p.normal[2] << '\n';
  }
  return s.str();
}

std::string tinyBinaryPcd() {
  std::string s = tinyHeader("binary");
  for (const auto& p : tinyPoints()) {
    char buf[2 + 4 * 6];
    std::memcpy(buf, &p.label, 2);
    std::memcpy(buf + 2, &p.x, 4);
    std::memcpy(buf + 6, &p.y, 4);
    std::memcpy(buf + 10, &p.z, 4);
    std::memcpy(buf + 14, p.normal.data(), 12);
    s.append(buf, sizeof(buf));
  }
  return s;
}

// ------------------------------------------------------------------ PNG + camera JSON

TEST(DepthIo, PngRoundTripKeepsDepthAndCamera) {
  const std::string dir = test::tempDir();
  const DepthMap map = syntheticMap();
  const double scale = 0.1;
  writeDepthPng(map, dir + "/d.png", dir + "/c.json", scale);
  const DepthMap back = readDepthPng(dir + "/d.png", dir + "/c.json");

  ASSERT_EQ(back.width(), map.width());
  ASSERT_EQ(back.height(), map.height());
  EXPECT_EQ(back.validCount(), map.validCount());
  double worst = 0.0;
  for (int v = 0; v < map.height(); ++v) {
    for (int u = 0; u < map.width(); ++u) {
      EXPECT_EQ(back.valid(u, v), map.valid(u, v)) << u << "," << v;
      worst = std::max(worst, std::abs(double(back.at(u, v)) - map.at(u, v)));
    }
  }
  EXPECT_LE(worst, scale / 2 / 1000.0 + 1e-6);  // half a unit, plus float rounding
  EXPECT_GT(worst, 0.0);                        // the depths were quantised, not copied
  const CameraModel& a = map.camera();
  const CameraModel& b = back.camera();
  EXPECT_EQ(b.fx, a.fx);
  EXPECT_EQ(b.fy, a.fy);
  EXPECT_EQ(b.cx, a.cx);
  EXPECT_EQ(b.cy, a.cy);
  EXPECT_EQ(b.min_range, a.min_range);
  EXPECT_EQ(b.max_range, a.max_range);
  EXPECT_LE((b.pose.matrix() - a.pose.matrix()).cwiseAbs().maxCoeff(), 1e-9);
}

// ---- BOP's own camera files: the dataset's camera.json and the per-image scene_camera.json.

TEST(DepthIoBop, DatasetCameraJsonGivesIntrinsicsAndTheCallersFrame) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/d.png", grayPng(6, 4, 16, [](int u, int) { return uint16_t(9000 + u); }));
  writeBytes(dir + "/camera.json",
             "{\"cx\": 2.5, \"cy\": 1.75, \"depth_scale\": 0.1, \"fx\": 520.5, \"fy\": 521.0,"
             " \"height\": 4, \"width\": 6}\n");
  DepthReadOptions options;
  options.camera_in_world = poseFromXyzRpy({0.1, 0.2, 1.5}, {3.1, 0.0, 0.4});
  const DepthMap map = readDepthPng(dir + "/d.png", dir + "/camera.json", options);
  const CameraModel& c = map.camera();
  EXPECT_EQ(c.fx, 520.5);
  EXPECT_EQ(c.fy, 521.0);
  EXPECT_EQ(c.cx, 2.5);
  EXPECT_EQ(c.cy, 1.75);
  EXPECT_EQ(c.width, 6);
  EXPECT_NEAR(map.at(3, 2), (9000 + 3) * 0.1 / 1000.0, 1e-6);
  EXPECT_LE((c.pose.matrix() - options.camera_in_world->matrix()).cwiseAbs().maxCoeff(), 1e-12);
  // Without a frame from the caller the camera's own is the world.
  EXPECT_TRUE(
      readDepthPng(dir + "/d.png", dir + "/camera.json").camera().pose.isApprox(Pose::Identity()));
}

TEST(DepthIoBop, SceneCameraJsonIsReadImageByImage) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/d.png", grayPng(6, 4, 16, [](int, int) { return uint16_t(900); }));
  // Two images: the second with its own intrinsics and pose; neither has a size (the image's).
  writeBytes(dir + "/scene_camera.json",
             "{\"0\": {\"cam_K\": [500, 0, 3, 0, 500, 2, 0, 0, 1], \"depth_scale\": 1.0},\n"
             " \"1\": {\"cam_K\": [610, 0, 2.9, 0, 611, 2.1, 0, 0, 1], \"depth_scale\": 0.5,"
             " \"cam_R_w2c\": [1, 0, 0, 0, -1, 0, 0, 0, -1], \"cam_t_w2c\": [0, 0, 1200],"
             " \"elev\": 30, \"mode\": 0}}\n");
  DepthReadOptions options;
  options.image_id = 1;
  const DepthMap one = readDepthPng(dir + "/d.png", dir + "/scene_camera.json", options);
  EXPECT_EQ(one.camera().fx, 610.0);
  EXPECT_EQ(one.camera().width, 6);
  EXPECT_EQ(one.camera().height, 4);
  EXPECT_NEAR(one.at(0, 0), 900 * 0.5 / 1000.0, 1e-6);
  // The camera in the world: the inverse of (R, t / 1000).
  EXPECT_NEAR(one.camera().pose.translation().z(), 1.2, 1e-12);
  options.image_id = 0;
  EXPECT_EQ(readDepthPng(dir + "/d.png", dir + "/scene_camera.json", options).camera().fx, 500.0);

  // An image the file does not have: the file and the id.
  options.image_id = 7;
  expectError([&] { readDepthPng(dir + "/d.png", dir + "/scene_camera.json", options); },
              dir + "/scene_camera.json", "7", "no entry for image 7");
  // Two images and no id: which one is asked for.
  expectError([&] { readDepthPng(dir + "/d.png", dir + "/scene_camera.json"); },
              dir + "/scene_camera.json", "image id", "--image-id");
  // An id for a file of one camera.
  writeBytes(dir + "/c.json", cameraJson(6, 4));
  options.image_id = 0;
  expectError([&] { readDepthPng(dir + "/d.png", dir + "/c.json", options); }, dir + "/c.json",
              "image id", "one camera");
}

TEST(DepthIoBadInput, CameraFileMixingTheConventions) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/d.png", grayPng(6, 4, 16, [](int, int) { return uint16_t(900); }));
  // BOP's dataset keys beside Handey's cam_K: named, not guessed.
  std::string json = cameraJson(6, 4);
  writeBytes(dir + "/c.json", json.insert(1, "\"cx\": 3, "));
  try {
    readDepthPng(dir + "/d.png", dir + "/c.json");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), dir + "/c.json");
    EXPECT_NE(std::string(e.what()).find("cam_K"), std::string::npos) << e.what();
  }
  // Half a pose, half a size.
  writeBytes(dir + "/c.json",
             "{\"cam_K\": [500, 0, 3, 0, 500, 2, 0, 0, 1], \"depth_scale\": 1.0,"
             " \"cam_R_w2c\": [1,0,0, 0,1,0, 0,0,1]}\n");
  expectError([&] { readDepthPng(dir + "/d.png", dir + "/c.json"); }, dir + "/c.json", "cam_t_w2c",
              "");
  writeBytes(dir + "/c.json",
             "{\"cam_K\": [500, 0, 3, 0, 500, 2, 0, 0, 1], \"depth_scale\": 1.0, \"width\": 6}\n");
  expectError([&] { readDepthPng(dir + "/d.png", dir + "/c.json"); }, dir + "/c.json", "height",
              "");
}

TEST(DepthIo, WriteRefusesDepthBeyondTheScale) {
  const std::string dir = test::tempDir();
  DepthMap map = syntheticMap();
  map.at(5, 6) = 7.0f;  // 7000 mm > 65535 x 0.1 mm
  expectError([&] { writeDepthPng(map, dir + "/d.png", dir + "/c.json", 0.1); }, dir + "/d.png",
              "depth", "exceeds 65535");
  // Nothing half-written.
  EXPECT_TRUE(readBytes(dir + "/d.png").empty());
  // A coarser scale covers it.
  writeDepthPng(map, dir + "/d.png", dir + "/c.json", 1.0);
  EXPECT_NEAR(readDepthPng(dir + "/d.png", dir + "/c.json").at(5, 6), 7.0, 0.0005);
}

TEST(DepthIo, HandWritten16BitPngReads) {
  // Checks the test's own PNG writer, on which the 8-bit test below relies.
  const std::string dir = test::tempDir();
  writeBytes(dir + "/d.png",
             grayPng(6, 4, 16, [](int u, int v) { return uint16_t(1000 + u + 100 * v); }));
  writeBytes(dir + "/c.json", cameraJson(6, 4));
  const DepthMap map = readDepthPng(dir + "/d.png", dir + "/c.json");
  EXPECT_FLOAT_EQ(map.at(5, 3), 1.305f);
  EXPECT_EQ(map.camera().fx, 500.0);
  EXPECT_EQ(map.validCount(), 24);
}

TEST(DepthIoBadInput, EmptyPngFile) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/d.png", "");
  writeBytes(dir + "/c.json", cameraJson(6, 4));
  expectError([&] { readDepthPng(dir + "/d.png", dir + "/c.json"); }, dir + "/d.png", "",
              "empty file");
}

TEST(DepthIoBadInput, EightBitPng) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/d.png", grayPng(6, 4, 8, [](int u, int) { return uint16_t(10 + u); }));
  writeBytes(dir + "/c.json", cameraJson(6, 4));
  expectError([&] { readDepthPng(dir + "/d.png", dir + "/c.json"); }, dir + "/d.png", "bit depth",
              "8-bit");
}

TEST(DepthIoBadInput, ImageSizeUnlikeCamera) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/d.png", grayPng(6, 4, 16, [](int, int) { return uint16_t(900); }));
  writeBytes(dir + "/c.json", cameraJson(8, 4));
  expectError([&] { readDepthPng(dir + "/d.png", dir + "/c.json"); }, dir + "/d.png", "width",
              "says width 8");
}

TEST(DepthIoBadInput, CameraWithoutCamK) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/d.png", grayPng(6, 4, 16, [](int, int) { return uint16_t(900); }));
  writeBytes(dir + "/c.json", cameraJson(6, 4, /*with_k=*/false));
  try {
    readDepthPng(dir + "/d.png", dir + "/c.json");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), dir + "/c.json");
    EXPECT_NE(std::string(e.what()).find("cam_K"), std::string::npos) << e.what();
  }
}

TEST(DepthIoBadInput, CameraKWithSkewAndUnknownKey) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/d.png", grayPng(6, 4, 16, [](int, int) { return uint16_t(900); }));
  std::string json = cameraJson(6, 4);
  writeBytes(dir + "/c.json", json.replace(json.find("500, 0,"), 7, "500, 2,"));
  expectError([&] { readDepthPng(dir + "/d.png", dir + "/c.json"); }, dir + "/c.json", "cam_K",
              "no skew");
  std::string extra = cameraJson(6, 4);
  writeBytes(dir + "/c.json", extra.insert(1, "\"fov\": 1, "));
  try {
    readDepthPng(dir + "/d.png", dir + "/c.json");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fov"), std::string::npos) << e.what();
  }
}

TEST(DepthIoBadInput, AllZeroDepthImage) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/d.png", grayPng(6, 4, 16, [](int, int) { return uint16_t(0); }));
  writeBytes(dir + "/c.json", cameraJson(6, 4));
  expectError([&] { readDepthPng(dir + "/d.png", dir + "/c.json"); }, dir + "/d.png", "depth",
              "has no valid pixels");
}

// ------------------------------------------------------------------ PCD

void expectTinyCloud(const DepthMap& map) {
  ASSERT_EQ(map.width(), kPcdWidth);
  ASSERT_EQ(map.height(), kPcdHeight);
  EXPECT_EQ(map.validCount(), kPcdWidth * kPcdHeight - 1);
  EXPECT_FALSE(map.valid(2, 1));
  EXPECT_NEAR(map.at(3, 2), 0.8 + 0.15 + 0.06, 1e-6);
  EXPECT_NEAR(map.camera().fx, kPcdFx, 1e-3);
  EXPECT_NEAR(map.camera().fy, kPcdFy, 1e-3);
  EXPECT_NEAR(map.camera().cx, kPcdCx, 1e-5);
  EXPECT_NEAR(map.camera().cy, kPcdCy, 1e-5);
}

TEST(DepthIoPcd, TinyAsciiAndBinaryLoadIdentically) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/a.pcd", tinyAsciiPcd());
  writeBytes(dir + "/b.pcd", tinyBinaryPcd());
  const DepthMap a = readPcd(dir + "/a.pcd");
  const DepthMap b = readPcd(dir + "/b.pcd");
  expectTinyCloud(a);
  expectTinyCloud(b);
  for (std::size_t i = 0; i < a.data().size(); ++i) EXPECT_NEAR(a.data()[i], b.data()[i], 1e-7);
  EXPECT_EQ(readPcdPoints(dir + "/a.pcd").size(), 11u);
  EXPECT_EQ(readPcdPoints(dir + "/b.pcd").size(), 11u);
}

TEST(DepthIoPcd, BackwardZFrameIsTurnedIntoTheOpticalFrame) {
  // The same points rotated 180 degrees about x (y up, z towards the viewer), as in PCL's
  // sample captures.
  const std::string dir = test::tempDir();
  std::string text = tinyHeader("ascii");
  std::ostringstream s;
  s.precision(9);
  for (const auto& p : tinyPoints()) {
    s << p.label << ' ' << p.x << ' ' << -p.y << ' ' << -p.z << " 0 0 1\n";
  }
  writeBytes(dir + "/f.pcd", text + s.str());
  writeBytes(dir + "/a.pcd", tinyAsciiPcd());
  const DepthMap flipped = readPcd(dir + "/f.pcd");
  const DepthMap plain = readPcd(dir + "/a.pcd");
  expectTinyCloud(flipped);
  for (std::size_t i = 0; i < plain.data().size(); ++i) {
    EXPECT_EQ(flipped.data()[i], plain.data()[i]);
  }
  EXPECT_TRUE(plain.camera().pose.isApprox(Pose::Identity()));
  EXPECT_NEAR(flipped.camera().pose.linear()(1, 1), -1.0, 1e-12);
  EXPECT_NEAR(flipped.camera().pose.linear()(2, 2), -1.0, 1e-12);
  const Eigen::Vector3d world = flipped.pointWorld(3, 2);
  EXPECT_NEAR(world.z(), -(0.8 + 0.15 + 0.06), 1e-6);  // back in the file's frame
}

TEST(DepthIoPcd, CameraHintIsUsedAndMustMatchSize) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/b.pcd", tinyBinaryPcd());
  CameraModel hint;
  hint.width = kPcdWidth;
  hint.height = kPcdHeight;
  hint.fx = 123.0;
  hint.pose = poseFromXyzRpy({1.0, 2.0, 3.0}, {0.1, 0.2, 0.3});
  const DepthMap map = readPcd(dir + "/b.pcd", &hint);
  EXPECT_EQ(map.camera().fx, 123.0);
  EXPECT_TRUE(map.camera().pose.isApprox(hint.pose));
  hint.width = 5;
  expectError([&] { readPcd(dir + "/b.pcd", &hint); }, dir + "/b.pcd", "WIDTH", "camera hint");
}

TEST(DepthIoPcd, RealBinaryCompressedCapture) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "depth/pcl_milk/milk_cartoon_all_small_clorox.pcd");
  const DepthMap map = readPcd(path);
  EXPECT_EQ(map.width(), 640);
  EXPECT_EQ(map.height(), 480);
  EXPECT_GT(map.validCount(), 150000);
  EXPECT_LT(map.validCount(), 640 * 480);
  EXPECT_GT(map.camera().fx, 500.0);
  EXPECT_LT(map.camera().fx, 600.0);
  EXPECT_NEAR(map.camera().fy, map.camera().fx, 0.05 * map.camera().fx);
  EXPECT_NEAR(map.camera().cx, 320.0, 20.0);
  EXPECT_NEAR(map.camera().cy, 240.0, 20.0);
  // Every point, projected with the estimated camera, lands on the pixel that holds its z.
  const std::vector<Eigen::Vector3f> points = readPcdPoints(path);
  ASSERT_EQ(points.size(), static_cast<std::size_t>(map.validCount()));
  int checked = 0;
  for (std::size_t i = 0; i < points.size(); i += 997) {
    // The capture's z points backwards: the reader turns it into the optical frame.
    const Eigen::Vector3d p = map.camera().pose.inverse() * points[i].cast<double>();
    const Eigen::Vector2d uv = map.camera().project(p);
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    EXPECT_NEAR(uv.x(), u, 0.05);
    EXPECT_NEAR(uv.y(), v, 0.05);
    ASSERT_TRUE(u >= 0 && u < map.width() && v >= 0 && v < map.height()) << uv.transpose();
    EXPECT_FLOAT_EQ(map.at(u, v), static_cast<float>(p.z()));
    EXPECT_NEAR((map.pointWorld(u, v) - points[i].cast<double>()).norm(), 0.0, 1e-3);
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

TEST(DepthIoPcd, RealMosdCapture) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "depth/mosd/test0.pcd");
  // DATA binary_compressed, FIELDS label x y z rgba: x is not the first field.
  const std::string head = readBytes(path).substr(0, 400);
  ASSERT_NE(head.find("DATA binary_compressed"), std::string::npos);
  const DepthMap map = readPcd(path);
  EXPECT_EQ(map.width(), 640);
  EXPECT_EQ(map.height(), 480);
  EXPECT_GT(map.validCount(), 150000);
  EXPECT_GT(map.camera().fx, 500.0);
  EXPECT_LT(map.camera().fx, 600.0);
  float z_min = 1e9f, z_max = 0.0f;
  for (float z : map.data()) {
    if (z > 0.0f) z_min = std::min(z_min, z), z_max = std::max(z_max, z);
  }
  EXPECT_GT(z_min, 0.3f);
  EXPECT_LT(z_max, 5.0f);
}

TEST(DepthIoPcd, UnorganizedCloudLoadsAsPointsOnly) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "depth/pcl_milk/milk.pcd");
  const std::vector<Eigen::Vector3f> points = readPcdPoints(path);
  EXPECT_GT(points.size(), 10000u);
  EXPECT_LE(points.size(), 12575u);
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<float>(points.size());
  // A carton under a metre from the sensor (PCL's captures have z pointing backwards).
  EXPECT_GT(std::abs(mean.z()), 0.3f);
  EXPECT_LT(std::abs(mean.z()), 2.0f);
  expectError([&] { readPcd(path); }, path, "HEIGHT", "unorganized");
}

TEST(DepthIoBadInput, PcdWithTruncatedBody) {
  const std::string dir = test::tempDir();
  const std::string full = tinyBinaryPcd();
  writeBytes(dir + "/t.pcd", full.substr(0, full.size() - 10));
  expectError([&] { readPcd(dir + "/t.pcd"); }, dir + "/t.pcd", "DATA", "truncated");
  std::string ascii = tinyAsciiPcd();
  writeBytes(dir + "/ta.pcd", ascii.substr(0, ascii.size() - 20));
  expectError([&] { readPcd(dir + "/ta.pcd"); }, dir + "/ta.pcd", "DATA", "truncated");
}

TEST(DepthIoBadInput, PcdUnknownDataModeAndMissingFile) {
  const std::string dir = test::tempDir();
  std::string text = tinyAsciiPcd();
  writeBytes(dir + "/u.pcd", text.replace(text.find("DATA ascii"), 10, "DATA packed"));
  expectError([&] { readPcd(dir + "/u.pcd"); }, dir + "/u.pcd", "DATA", "unknown mode 'packed'");
  try {
    readPcd(dir + "/absent.pcd");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("absent.pcd"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace handey
