// The strict JSON reader (core/common/json_internal) that every file format uses.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <random>

#include "core/common/error.hpp"
#include "core/common/json_internal.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::expectError;

TEST(JsonReader, SyntaxErrorGivesLineAndColumn) {
  const std::string text = "{\n  \"a\": 1,\n  \"b\": ]\n}\n";
  expectError([&] { parseJsonStrict(text, "f.json"); }, "f.json", "b", "line 3, column 8");
  expectError([&] { parseJsonStrict("{\n  \"a\": [1, 2,\n", "f.json"); }, "f.json", "a[2]",
              "malformed JSON at line 3");
  expectError([&] { parseJsonStrict("", "empty.json"); }, "empty.json", "", "malformed JSON");
}

TEST(JsonReader, NanLiteralIsMalformed) {
  expectError([&] { parseJsonStrict("{\"x\": [0, NaN]}", "f.json"); }, "f.json", "x[1]",
              "line 1, column 11");
}

TEST(JsonReader, DuplicateKeyNamesTheField) {
  expectError([&] { parseJsonStrict("{\"a\": [{\"b\": 1, \"b\": 2}]}", "f.json"); }, "f.json",
              "a[0].b", "duplicate key 'b'");
}

TEST(JsonReader, OverflowingNumberNamesTheField) {
  const std::string text = "{\"p\": {\"xyz\": [0, 1e999, 0]}}";
  expectError([&] { parseJsonStrict(text, "f.json"); }, "f.json", "p.xyz[1]", "1e999");
  expectError([&] { parseJsonStrict("[-1e999]", "f.json"); }, "f.json", "[0]", "not a finite");
  // Underflow is harmless: it reads as zero.
  EXPECT_EQ(parseJsonStrict("[1e-400]", "f.json")[0].get<double>(), 0.0);
}

TEST(JsonReader, UnknownKeyListsAllowedKeys) {
  const Json doc = parseJsonStrict("{\"body\": {\"name\": \"a\", \"colour\": [1, 0, 0]}}", "f");
  const JsonCursor body = JsonCursor(doc, "f").require("body");
  expectError(
      [&] {
        body.expectKeys({"name", "color"});
      },
      "f", "body.colour", "unknown key 'colour' (allowed: name, color)");
  EXPECT_NO_THROW(body.expectKeys({"colour", "name"}));
}

TEST(JsonReader, MissingKeyAndWrongTypes) {
  const Json doc = parseJsonStrict(
      "{\"n\": \"NaN\", \"s\": 3, \"i\": 640.0, \"f\": 2.5, \"b\": true, \"neg\": -1}", "f");
  const JsonCursor c(doc, "f");
  expectError([&] { c.require("missing"); }, "f", "missing", "missing required key 'missing'");
  expectError([&] { c.require("n").number(); }, "f", "n", "expected a number, got string \"NaN\"");
  expectError([&] { c.require("s").string(); }, "f", "s", "expected a string, got number 3");
  EXPECT_EQ(c.require("i").integer(), 640);
  expectError([&] { c.require("f").integer(); }, "f", "f", "expected an integer");
  EXPECT_TRUE(c.require("b").boolean());
  expectError([&] { c.require("neg").positive(); }, "f", "neg", "must be > 0, got -1");
  expectError([&] { c.require("neg").nonNegative(); }, "f", "neg", "must be >= 0");
  EXPECT_FALSE(c.optional("absent").has_value());
  ASSERT_TRUE(c.optional("f").has_value());
  EXPECT_EQ(c.optional("f")->number(), 2.5);
}

TEST(JsonReader, FixedLengthArrays) {
  const Json doc =
      parseJsonStrict("{\"v\": [1, 2], \"q\": [1, 2, 3, 4, 5, 6], \"m\": [1, \"x\"]}", "f");
  const JsonCursor c(doc, "f");
  expectError([&] { c.require("v").vec3(); }, "f", "v", "expected an array of 3 numbers, got 2");
  EXPECT_EQ(c.require("v").vec2(), Eigen::Vector2d(1, 2));
  EXPECT_EQ(c.require("q").numbers(6).size(), 6u);
  expectError([&] { c.require("q").numbers(7); }, "f", "q", "7 numbers, got 6");
  expectError([&] { c.require("m").vec2(); }, "f", "m[1]", "expected a number");
}

TEST(JsonReader, PoseRpyAndQuaternion) {
  const Json doc = parseJsonStrict(R"({
    "rpy": {"xyz": [1, 2, 3], "rpy": [0, 0, 1.5707963267948966]},
    "quat": {"xyz": [0, 0, 0], "quat_xyzw": [0, 0, 2, 2]},
    "both": {"xyz": [0, 0, 0], "rpy": [0, 0, 0], "quat_xyzw": [0, 0, 0, 1]},
    "none": {"xyz": [0, 0, 0]},
    "zero": {"xyz": [0, 0, 0], "quat_xyzw": [0, 0, 0, 0]},
    "typo": {"xyz": [0, 0, 0], "rpy": [0, 0, 0], "rot": 1},
    "short": {"xyz": [0, 0], "rpy": [0, 0, 0]}
  })",
                                   "f");
  const JsonCursor c(doc, "f");
  const Pose p = c.require("rpy").pose();
  EXPECT_TRUE(p.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_TRUE((p.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  const Pose q = c.require("quat").pose();  // normalised: 90 degrees about z
  EXPECT_TRUE((q.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  expectError([&] { c.require("both").pose(); }, "f", "both", "not both");
  expectError([&] { c.require("none").pose(); }, "f", "none", "missing orientation");
  expectError([&] { c.require("zero").pose(); }, "f", "zero.quat_xyzw", "zero length");
  expectError([&] { c.require("typo").pose(); }, "f", "typo.rot", "unknown key 'rot'");
  expectError([&] { c.require("short").pose(); }, "f", "short.xyz", "3 numbers, got 2");
}

TEST(JsonWriter, PoseRoundTripIsExact) {
  std::mt19937 rng(20240611);  // fixed seed: reproducible
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  std::uniform_real_distribution<double> coord(-2.0, 2.0);
  std::vector<Pose> poses;
  for (int i = 0; i < 200; ++i) {
    Eigen::Vector3d xyz, rpy;
    for (int k = 0; k < 3; ++k) xyz[k] = coord(rng);  // drawn in a fixed order
    for (int k = 0; k < 3; ++k) rpy[k] = angle(rng);
    poses.push_back(poseFromXyzRpy(xyz, rpy));
  }
  // Gimbal lock, where roll-pitch-yaw loses precision: written as a quaternion instead.
  poses.push_back(poseFromXyzRpy(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, -M_PI / 2, 0)));
  poses.push_back(
      poseFromXyzRpy(Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0.3, M_PI / 2 - 1e-7, 1)));
  Json doc = Json::array();
  for (const Pose& p : poses) doc.push_back(poseToJson(p));
  const std::string text = formatJson(doc);
  const Json back = parseJsonStrict(text, "roundtrip.json");
  const JsonCursor c(back, "roundtrip.json");
  ASSERT_EQ(c.size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Pose r = c.at(i).pose();
    // A rotation through 3 or 4 numbers costs a few units in the last place (2.2e-16 each).
    EXPECT_LE((r.matrix() - poses[i].matrix()).cwiseAbs().maxCoeff(), 2e-15) << "pose " << i;
    EXPECT_EQ(r.translation(), poses[i].translation()) << "translations are exact";
  }
  EXPECT_TRUE(back[poses.size() - 1].contains("quat_xyzw")) << back[poses.size() - 1].dump();
  EXPECT_TRUE(back[0].contains("rpy"));
}

TEST(JsonWriter, ShortAnglesStayShort) {
  const Pose p = poseFromXyzRpy(Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0.1, -0.2, 2.5));
  const Json j = poseToJson(p);
  EXPECT_EQ(j.dump(), R"({"xyz":[0.1,0.2,0.3],"rpy":[0.1,-0.2,2.5]})");
  const Pose turned = poseFromXyzRpy(Eigen::Vector3d::Zero(), Eigen::Vector3d(M_PI, 0, -M_PI / 2));
  EXPECT_EQ(poseToJson(turned)["rpy"], toJson(std::vector<double>{M_PI, 0, -M_PI / 2}))
      << poseToJson(turned).dump();
  // Saving what was read gives the same text again.
  const Json back = parseJsonStrict(j.dump(), "f");
  EXPECT_EQ(poseToJson(JsonCursor(back, "f").pose()).dump(), j.dump());
}

TEST(JsonWriter, FormatKeepsShortContainersOnOneLine) {
  Json doc = Json::object();
  doc["format"] = "x/1";
  doc["v"] = toJson(std::vector<double>{0.1, 1.0 / 3.0, 2});
  Json long_array = Json::array();
  for (int i = 0; i < 40; ++i) long_array.push_back(1.0 / 7.0);
  doc["long"] = long_array;
  const std::string text = formatJson(doc);
  EXPECT_NE(text.find("\"v\": [0.1, 0.3333333333333333, 2.0]"), std::string::npos) << text;
  EXPECT_EQ(text.find("\"format\""), 4u) << "keys keep the writer's order, indent 2";
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t end = text.find('\n', start);
    EXPECT_LE(end - start, 100u) << "line too long";
    start = end + 1;
  }
  EXPECT_EQ(parseJsonStrict(text, "f"), doc);
  Json bad = Json::array({std::nan("")});
  EXPECT_THROW(formatJson(bad), std::invalid_argument);
  EXPECT_THROW(toJson(std::vector<double>{INFINITY}), std::invalid_argument);
}

TEST(JsonReader, DeepNestingIsRefusedBeforeItIsWalked) {
  const std::string deep =
      std::string(kMaxJsonDepth + 1, '[') + std::string(kMaxJsonDepth + 1, ']');
  std::string field;  // where it stopped: 64 arrays deep
  for (std::size_t k = 0; k < kMaxJsonDepth; ++k) field += "[0]";
  expectError([&] { parseJsonStrict(deep, "deep.json"); }, "deep.json", field,
              "nested deeper than 64");
  // A million levels: refused at level 65, no stack exhaustion.
  const std::string hostile(1000000, '[');
  expectError([&] { parseJsonStrict(hostile, "hostile.json"); }, "hostile.json", field,
              "nested deeper");
  const std::string fine = std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']');
  EXPECT_NO_THROW(parseJsonStrict(fine, "ok.json"));
}

TEST(JsonReader, AFileAboveTheSizeLimitIsRefusedBeforeItIsRead) {
  const std::string path = test::tempDir() + "/big.json";
  {
    std::ofstream out(path, std::ios::binary);
    out.seekp(static_cast<std::streamoff>(kMaxJsonBytes) + 10);  // sparse: nothing is written
    out.put(' ');
  }
  expectError([&] { readJsonFile(path); }, path, "", "more than the limit");
}

}  // namespace
}  // namespace handey
