// Limits against hostile depth inputs (depth_limits.hpp): PNGs and PCDs above the size limits,
// headers declaring more pixels or points than allowed, points too large, and bodies shorter
// than their header promises are refused before decoding or allocating. "Too big" files are
// sparse (truncate), so the tests are quick and take no disk.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>

#include "core/common/error.hpp"
#include "core/perception/depth_io.hpp"
#include "core/perception/depth_limits.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::expectError;

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

void resize(const std::string& path, std::uintmax_t size) {
  ASSERT_EQ(::truncate(path.c_str(), static_cast<off_t>(size)), 0) << path;
}

std::string bigEndian(std::uint32_t v) {
  std::string out(4, '\0');
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((v >> (24 - 8 * i)) & 0xff);
  return out;
}

// The PNG signature and an IHDR chunk (its CRC left zero: it is never decoded), nothing else.
std::string pngHeader(std::uint32_t width, std::uint32_t height, int bit_depth, int colour_type) {
  std::string out = "\x89PNG\r\n\x1a\n";
  out += bigEndian(13) + "IHDR" + bigEndian(width) + bigEndian(height);
  out += static_cast<char>(bit_depth);
  out += static_cast<char>(colour_type);
  out += std::string(3, '\0') + bigEndian(0);
  return out;
}

std::string cameraJson(int width, int height) {
  return "{\"cam_K\": [500, 0, 3, 0, 500, 2, 0, 0, 1], \"depth_scale\": 0.1, "
         "\"cam_R_w2c\": [1, 0, 0, 0, 1, 0, 0, 0, 1], \"cam_t_w2c\": [0, 0, 0], \"width\": " +
         std::to_string(width) + ", \"height\": " + std::to_string(height) + "}";
}

std::string pcdHeader(const std::string& data, const std::string& width, const std::string& height,
                      const std::string& points, const std::string& fields = "x y z",
                      const std::string& size = "4 4 4", const std::string& type = "F F F",
                      const std::string& count = "1 1 1") {
  return "VERSION 0.7\nFIELDS " + fields + "\nSIZE " + size + "\nTYPE " + type + "\nCOUNT " +
         count + "\nWIDTH " + width + "\nHEIGHT " + height + "\nVIEWPOINT 0 0 0 1 0 0 0\n" +
         (points.empty() ? "" : "POINTS " + points + "\n") + "DATA " + data + "\n";
}

std::string sizes(std::uint32_t compressed, std::uint32_t uncompressed) {
  std::string out(8, '\0');
  std::memcpy(out.data(), &compressed, 4);
  std::memcpy(out.data() + 4, &uncompressed, 4);
  return out;
}

class DepthLimits : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::tempDir();
    writeBytes(camera(), cameraJson(8, 6));
  }
  std::string camera() const { return dir_ + "/c.json"; }
  std::string file(const std::string& name) const { return dir_ + "/" + name; }
  std::string dir_;
};

TEST_F(DepthLimits, PngAboveTheSizeLimitIsRefusedBeforeItIsRead) {
  writeBytes(file("big.png"), pngHeader(8, 6, 16, 0));
  resize(file("big.png"), kMaxDepthPngBytes + 1);
  expectError([&] { readDepthPng(file("big.png"), camera()); }, file("big.png"), "",
              "is 67108865 bytes, more than the limit of 67108864 for a depth PNG");
}

TEST_F(DepthLimits, PngHeaderDeclaringTooManyPixelsIsRefusedBeforeDecoding) {
  // Only the header is there: had it been decoded, the message would be about the data.
  writeBytes(file("wide.png"), pngHeader(4097, 4096, 16, 0));
  expectError([&] { readDepthPng(file("wide.png"), camera()); }, file("wide.png"), "IHDR",
              "declares 4097 x 4096 pixels; a depth map has 1 to 16777216 pixels");
  // At the limit the pixel count passes; the camera's size is what differs then.
  writeBytes(file("limit.png"), pngHeader(4096, 4096, 16, 0));
  expectError([&] { readDepthPng(file("limit.png"), camera()); }, file("limit.png"), "width",
              "image is 4096 pixels wide");
  writeBytes(file("zero.png"), pngHeader(0, 6, 16, 0));
  expectError([&] { readDepthPng(file("zero.png"), camera()); }, file("zero.png"), "IHDR",
              "declares 0 x 6 pixels");
}

TEST_F(DepthLimits, PngHeaderOtherThanSixteenBitGreyIsRefusedBeforeDecoding) {
  writeBytes(file("8.png"), pngHeader(8, 6, 8, 0));
  expectError([&] { readDepthPng(file("8.png"), camera()); }, file("8.png"), "bit depth",
              "8-bit image; a depth map is a single-channel 16-bit image");
  writeBytes(file("rgb.png"), pngHeader(8, 6, 16, 2));
  expectError([&] { readDepthPng(file("rgb.png"), camera()); }, file("rgb.png"), "channels",
              "3 channels (RGB)");
  writeBytes(file("cut.png"), pngHeader(8, 6, 16, 0).substr(0, 20));
  expectError([&] { readDepthPng(file("cut.png"), camera()); }, file("cut.png"), "IHDR",
              "missing or truncated PNG header");
  writeBytes(file("pgm.png"), "P5\n8 6\n65535\n");
  expectError([&] { readDepthPng(file("pgm.png"), camera()); }, file("pgm.png"), "",
              "not a PNG image");
}

TEST_F(DepthLimits, DevicesAndPipesAreRefused) {
  // Their size is unknown, so reading them might never end.
  expectError([&] { readDepthPng("/dev/zero", camera()); }, "/dev/zero", "",
              "is not a regular file");
  expectError([&] { readPcd("/dev/zero"); }, "/dev/zero", "", "is not a regular file");
}

TEST_F(DepthLimits, PcdAboveTheSizeLimitIsRefusedBeforeItIsRead) {
  writeBytes(file("big.pcd"), pcdHeader("binary", "4", "3", "12"));
  resize(file("big.pcd"), kMaxPcdBytes + 1);
  expectError([&] { readPcd(file("big.pcd")); }, file("big.pcd"), "",
              "is 1073741825 bytes, more than the limit of 1073741824 for a PCD file");
}

TEST_F(DepthLimits, PcdDeclaringTooManyPointsIsRefused) {
  writeBytes(file("points.pcd"), pcdHeader("binary", "16777217", "1", "16777217"));
  expectError([&] { readPcd(file("points.pcd")); }, file("points.pcd"), "POINTS",
              "16777217 points, more than the limit of 16777216");
  writeBytes(file("dims.pcd"), pcdHeader("binary", "5000", "5000", ""));
  expectError([&] { readPcd(file("dims.pcd")); }, file("dims.pcd"), "WIDTH",
              "WIDTH x HEIGHT = 5000 x 5000 points, more than the limit of 16777216");
}

TEST_F(DepthLimits, PcdPointLargerThanTheLimitIsRefused) {
  // 8 bytes x 9000 elements: a point of 72 KB.
  writeBytes(file("fat.pcd"),
             pcdHeader("binary", "4", "3", "12", "x y z d", "4 4 4 8", "F F F F", "1 1 1 9000"));
  expectError([&] { readPcd(file("fat.pcd")); }, file("fat.pcd"), "COUNT",
              "a point takes more than 65536 bytes");
}

TEST_F(DepthLimits, PcdBodyShorterThanTheHeaderPromisesIsRefusedBeforeReading) {
  // 4096 x 4096 points of 12 bytes promised, 12 bytes there.
  writeBytes(file("short.pcd"), pcdHeader("binary", "4096", "4096", "") + std::string(12, '\0'));
  expectError([&] { readPcd(file("short.pcd")); }, file("short.pcd"), "DATA",
              "truncated binary body: 12 bytes, 201326592 needed for POINTS 16777216");
  writeBytes(file("short_ascii.pcd"), pcdHeader("ascii", "100", "100", "") + "0 0 1\n");
  expectError([&] { readPcd(file("short_ascii.pcd")); }, file("short_ascii.pcd"), "DATA",
              "truncated ascii body: 10000 points of 3 values need at least 59999 bytes");
}

TEST_F(DepthLimits, PcdAsciiPointsMustHoldOneValuePerElement) {
  // A short line followed by a long one adds up to the right number of values; without the
  // check every value after it would land in the wrong field.
  writeBytes(file("ragged.pcd"), pcdHeader("ascii", "2", "2", "") + "0 0 1\n0 0\n1 0 1 0\n0 1 1\n");
  expectError([&] { readPcd(file("ragged.pcd")); }, file("ragged.pcd"), "DATA",
              "ragged points: point 1 of 4 has 2 values, the fields hold 3");
  writeBytes(file("long.pcd"), pcdHeader("ascii", "2", "2", "") + "0 0 1 7\n0 0 1\n1 0 1\n0 1 1\n");
  expectError([&] { readPcd(file("long.pcd")); }, file("long.pcd"), "DATA",
              "ragged points: point 0 of 4 has more than the 3 values the fields hold");
}

TEST_F(DepthLimits, PcdCompressedSizesAreCheckedBeforeAllocating) {
  // 4096 x 4096 points of 128 bytes would decompress to 2 GiB.
  writeBytes(file("huge.pcd"), pcdHeader("binary_compressed", "4096", "4096", "", "x y z d",
                                         "4 4 4 4", "F F F F", "1 1 1 29") +
                                   sizes(16, 2147483648u) + std::string(16, '\0'));
  expectError([&] { readPcd(file("huge.pcd")); }, file("huge.pcd"), "DATA",
              "uncompressed size 2147483648 bytes, more than the limit of 1073741824");
  writeBytes(file("cut.pcd"), pcdHeader("binary_compressed", "4", "3", "") + sizes(5000, 144) +
                                  std::string(40, '\0'));
  expectError([&] { readPcd(file("cut.pcd")); }, file("cut.pcd"), "DATA",
              "truncated binary_compressed body: 40 bytes, header says 5000");
  writeBytes(file("ratio.pcd"), pcdHeader("binary_compressed", "64", "64", "") +
                                    sizes(4, 64 * 64 * 12) + std::string(4, '\0'));
  expectError([&] { readPcd(file("ratio.pcd")); }, file("ratio.pcd"), "DATA",
              "uncompressed size 49152 cannot come from 4 compressed bytes");
}

}  // namespace
}  // namespace handey
