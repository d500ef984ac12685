#include "core/perception/depth_io.hpp"

#include <liblzf/lzf.h>
#include <png.h>
#include <zlib.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <new>
#include <sstream>

#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/common/json_internal.hpp"
#include "core/perception/depth_limits.hpp"

namespace handey {
namespace {

// The size of a regular file, refused (InputError) above `limit` before anything is read. A
// device or a pipe is refused too: its size is unknown, so reading it could never end.
std::uintmax_t checkedFileSize(const std::string& path, std::uintmax_t limit, const char* what) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) throw InputError(path, "", "cannot open file (missing or unreadable)");
  if (!fs::is_regular_file(status)) throw InputError(path, "", "is not a regular file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw InputError(path, "", "cannot read file: " + ec.message());
  if (size > limit) {
    throw InputError(path, "",
                     "is " + std::to_string(size) + " bytes, more than the limit of " +
                         std::to_string(limit) + " for " + what);
  }
  return size;
}

std::uint32_t bigEndian32(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
  return v;
}

// The PNG signature and the IHDR chunk that must follow it (width, height, bit depth, colour
// type), checked before anything is decoded: a 16-bit single-channel image of the camera's
// size and within kMaxDepthPixels. A camera file without a size (BOP's per-image entries)
// takes the image's (adopt_size).
void checkDepthPngHeader(const std::string& png_path, const std::string& camera_json_path,
                         CameraModel& cam, bool adopt_size) {
  const std::string head = readFilePrefix(png_path, 26);
  static const char kSignature[] = "\x89PNG\r\n\x1a\n";
  if (head.size() < 8 || head.compare(0, 8, kSignature, 8) != 0) {
    throw InputError(png_path, "", "not a PNG image (no PNG signature)");
  }
  if (head.size() < 26 || head.compare(12, 4, "IHDR") != 0) {
    throw InputError(png_path, "IHDR", "missing or truncated PNG header (truncated file?)");
  }
  const std::uint64_t width = bigEndian32(head, 16), height = bigEndian32(head, 20);
  if (width == 0 || height == 0 || width * height > kMaxDepthPixels) {
    throw InputError(png_path, "IHDR",
                     "declares " + std::to_string(width) + " x " + std::to_string(height) +
                         " pixels; a depth map has 1 to " + std::to_string(kMaxDepthPixels) +
                         " pixels");
  }
  const int bit_depth = static_cast<unsigned char>(head[24]);
  const int colour_type = static_cast<unsigned char>(head[25]);
  if (colour_type != 0) {
    const char* what = colour_type == 2   ? "3 channels (RGB)"
                       : colour_type == 3 ? "a palette of colours"
                       : colour_type == 4 ? "2 channels (grey and alpha)"
                       : colour_type == 6 ? "4 channels (RGBA)"
                                          : "an unknown colour type";
    throw InputError(png_path, "channels",
                     std::string(what) + "; a depth map is a single-channel 16-bit image");
  }
  if (bit_depth != 16) {
    throw InputError(
        png_path, "bit depth",
        std::to_string(bit_depth) + "-bit image; a depth map is a single-channel 16-bit image");
  }
  if (adopt_size) {
    cam.width = static_cast<int>(width);
    cam.height = static_cast<int>(height);
  }
  if (static_cast<int>(width) != cam.width) {
    throw InputError(png_path, "width",
                     "image is " + std::to_string(width) + " pixels wide, " + camera_json_path +
                         " says width " + std::to_string(cam.width));
  }
  if (static_cast<int>(height) != cam.height) {
    throw InputError(png_path, "height",
                     "image is " + std::to_string(height) + " pixels high, " + camera_json_path +
                         " says height " + std::to_string(cam.height));
  }
}

// ------------------------------------------------------------------ camera JSON

struct BopCamera {
  CameraModel camera;
  double depth_scale = 1.0;
  bool has_size = true;  // width and height given (BOP's per-image entries have none)
  bool has_pose = true;  // cam_R_w2c and cam_t_w2c given
  std::string source;    // the file, and the image id when it came from a per-image file
};

// The intrinsics as BOP's per-image entries and Handey's own files have them, or as BOP's
// dataset-level camera.json has them (fx, fy, cx, cy beside width and height).
void readIntrinsics(const JsonCursor& root, bool bop_dataset, CameraModel& c) {
  if (!bop_dataset) {
    const JsonCursor k_cursor = root.require("cam_K");
    const std::vector<double> k = k_cursor.numbers(9);
    if (k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0) {
      k_cursor.fail("must be [fx,0,cx, 0,fy,cy, 0,0,1] (no skew, last row 0 0 1), got " +
                    k_cursor.describe());
    }
    if (!(k[0] > 0.0) || !(k[4] > 0.0)) {
      k_cursor.fail("fx and fy must be > 0, got " + k_cursor.describe());
    }
    c.fx = k[0];
    c.cx = k[2];
    c.fy = k[4];
    c.cy = k[5];
    return;
  }
  c.fx = root.require("fx").positive();
  c.fy = root.require("fy").positive();
  c.cx = root.require("cx").number();
  c.cy = root.require("cy").number();
}

// One camera object: cam_K (or fx, fy, cx, cy) and depth_scale; the size, the pose in the
// world and the ranges where given. Keys of both conventions at once are refused.
BopCamera readCameraObject(const JsonCursor& root) {
  const bool bop_dataset = root.has("fx") || root.has("fy") || root.has("cx") || root.has("cy");
  if (bop_dataset) {
    root.expectKeys({"fx", "fy", "cx", "cy", "depth_scale", "width", "height", "min_range",
                     "max_range", "cam_R_w2c", "cam_t_w2c"});
  } else {
    // BOP's per-image entries also carry the view's elevation and mode, which are not used.
    root.expectKeys({"cam_K", "depth_scale", "cam_R_w2c", "cam_t_w2c", "width", "height",
                     "min_range", "max_range", "elev", "mode"});
  }
  BopCamera out;
  CameraModel& c = out.camera;
  readIntrinsics(root, bop_dataset, c);
  out.depth_scale = root.require("depth_scale").positive();

  const auto r_given = root.optional("cam_R_w2c");
  const auto t_given = root.optional("cam_t_w2c");
  if (r_given.has_value() != t_given.has_value()) {
    root.require(r_given ? "cam_t_w2c" : "cam_R_w2c");  // fails naming the one missing
  }
  out.has_pose = r_given.has_value();
  if (r_given) {
    const JsonCursor& r_cursor = *r_given;
    const std::vector<double> r = r_cursor.numbers(9);
    Eigen::Matrix3d rot;
    rot << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
    const double ortho_err =
        (rot * rot.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (ortho_err > 1e-6 || rot.determinant() < 0.0) {
      r_cursor.fail("is not a rotation (|R R^T - I| = " + shortNumber(ortho_err, 12) +
                    ", det = " + shortNumber(rot.determinant(), 12) + "): " + r_cursor.describe());
    }
    const Eigen::Vector3d t_mm = t_given->vec3();
    Pose w2c = Pose::Identity();
    w2c.linear() = rot;
    w2c.translation() = t_mm / 1000.0;
    c.pose = w2c.inverse();
  }

  const auto w_given = root.optional("width");
  const auto h_given = root.optional("height");
  if (w_given.has_value() != h_given.has_value()) root.require(w_given ? "height" : "width");
  out.has_size = w_given.has_value();
  if (out.has_size) {
    for (const char* key : {"width", "height"}) {
      const JsonCursor cursor = root.require(key);
      const int value = cursor.integer();
      if (value <= 0) cursor.fail("must be a positive integer, got " + cursor.describe());
      (std::string(key) == "width" ? c.width : c.height) = value;
    }
  }
  if (auto min_range = root.optional("min_range")) c.min_range = min_range->nonNegative();
  if (auto max_range = root.optional("max_range")) {
    c.max_range = max_range->positive();
    if (c.max_range <= c.min_range) {
      max_range->fail("must exceed min_range " + shortNumber(c.min_range, 12) + ", got " +
                      max_range->describe());
    }
  }
  return out;
}

bool isImageId(const std::string& key) {
  return !key.empty() && key.size() <= 9 &&
         std::all_of(key.begin(), key.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
}

// A camera file in any of the three conventions: Handey's own (one camera with its pose), BOP's
// camera.json (the dataset's intrinsics) and BOP's scene_camera.json (an entry per image id,
// the one `options.image_id` names, or the only one).
BopCamera readBopCamera(const std::string& path, const DepthReadOptions& options = {}) {
  const Json doc = readJsonFile(path);
  const JsonCursor root(doc, path);
  const auto members = root.members();
  const bool per_image =
      !members.empty() &&
      std::all_of(members.begin(), members.end(), [](const auto& m) { return isImageId(m.first); });
  if (!per_image) {
    if (options.image_id) {
      throw InputError(path, "image id",
                       "--image-id " + std::to_string(*options.image_id) +
                           " was given, but this camera file has one camera, not an entry per "
                           "image (BOP's scene_camera.json)");
    }
    BopCamera out = readCameraObject(root);
    out.source = path;
    return out;
  }
  std::string key;
  if (options.image_id) {
    key = std::to_string(*options.image_id);
    if (!root.has(key)) {
      throw InputError(path, key,
                       "no entry for image " + key + " (the file has " +
                           std::to_string(members.size()) + " images, ids " +
                           members.front().first + " to " + members.back().first + ")");
    }
  } else if (members.size() == 1) {
    key = members.front().first;
  } else {
    throw InputError(path, "image id",
                     "a per-image camera file (BOP's scene_camera.json) of " +
                         std::to_string(members.size()) +
                         " images: say which with --image-id (ids " + members.front().first +
                         " to " + members.back().first + ")");
  }
  BopCamera out = readCameraObject(root.require(key));
  out.source = path + " (image " + key + ")";
  return out;
}

// ------------------------------------------------------------------ PCD

enum class PcdData { kAscii, kBinary, kBinaryCompressed };

struct PcdHeader {
  std::vector<std::string> fields;
  std::vector<int> sizes;
  std::vector<char> types;
  std::vector<int> counts;
  int width = -1;
  int height = 1;
  long points = -1;
  double viewpoint[7] = {0, 0, 0, 1, 0, 0, 0};
  PcdData data = PcdData::kAscii;
  std::size_t body_offset = 0;  // first byte after the DATA line
};

std::vector<std::string> tokens(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  std::string t;
  while (in >> t) out.push_back(t);
  return out;
}

long parseLong(const std::string& path, const std::string& field, const std::string& text) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0) {
    throw InputError(path, field, "expected an integer, got '" + text + "'");
  }
  return v;
}

double parseDouble(const std::string& path, const std::string& field, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0') {
    throw InputError(path, field, "expected a number, got '" + text + "'");
  }
  return v;
}

PcdHeader parsePcdHeader(const std::string& path, const std::string& bytes) {
  PcdHeader h;
  std::size_t pos = 0;
  bool have_data = false;
  bool have_fields = false, have_size = false, have_type = false, have_count = false;
  while (pos < bytes.size() && !have_data) {
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    std::string line = bytes.substr(pos, eol - pos);
    pos = std::min(eol + 1, bytes.size());
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::vector<std::string> tok = tokens(line);
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::string& key = tok[0];
    const std::vector<std::string> args(tok.begin() + 1, tok.end());
    if (key == "VERSION") {
    } else if (key == "FIELDS" || key == "COLUMNS") {
      h.fields = args;
      have_fields = true;
    } else if (key == "SIZE") {
      for (const auto& a : args) {
        const long s = parseLong(path, "SIZE", a);
        if (s != 1 && s != 2 && s != 4 && s != 8) {
          throw InputError(path, "SIZE", "must be 1, 2, 4 or 8, got '" + a + "'");
        }
        h.sizes.push_back(static_cast<int>(s));
      }
      have_size = true;
    } else if (key == "TYPE") {
      for (const auto& a : args) {
        if (a != "F" && a != "I" && a != "U") {
          throw InputError(path, "TYPE", "must be F, I or U, got '" + a + "'");
        }
        h.types.push_back(a[0]);
      }
      have_type = true;
    } else if (key == "COUNT") {
      for (const auto& a : args) {
        const long n = parseLong(path, "COUNT", a);
        if (n < 1 || n > 1000000) throw InputError(path, "COUNT", "must be >= 1, got '" + a + "'");
        h.counts.push_back(static_cast<int>(n));
      }
      have_count = true;
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      if (args.size() != 1) throw InputError(path, key, "expected one integer");
      const long v = parseLong(path, key, args[0]);
      if (v < 0 || v > 100000000) throw InputError(path, key, "out of range: '" + args[0] + "'");
      if (key == "WIDTH")
        h.width = static_cast<int>(v);
      else if (key == "HEIGHT")
        h.height = static_cast<int>(v);
      else
        h.points = v;
    } else if (key == "VIEWPOINT") {
      if (args.size() != 7) throw InputError(path, "VIEWPOINT", "expected 7 numbers");
      for (int i = 0; i < 7; ++i) h.viewpoint[i] = parseDouble(path, "VIEWPOINT", args[i]);
    } else if (key == "DATA") {
      if (args.size() != 1) throw InputError(path, "DATA", "expected one mode");
      if (args[0] == "ascii")
        h.data = PcdData::kAscii;
      else if (args[0] == "binary")
        h.data = PcdData::kBinary;
      else if (args[0] == "binary_compressed")
        h.data = PcdData::kBinaryCompressed;
      else {
        throw InputError(path, "DATA",
                         "unknown mode '" + args[0] + "' (ascii, binary, binary_compressed)");
      }
      have_data = true;
    } else {
      throw InputError(path, "header", "unknown PCD header line '" + line.substr(0, 60) + "'");
    }
  }
  if (!have_data) throw InputError(path, "DATA", "missing (not a PCD file?)");
  if (!have_fields || h.fields.empty()) throw InputError(path, "FIELDS", "missing");
  if (!have_size || h.sizes.size() != h.fields.size()) {
    throw InputError(path, "SIZE", "missing or not one entry per field");
  }
  if (!have_type || h.types.size() != h.fields.size()) {
    throw InputError(path, "TYPE", "missing or not one entry per field");
  }
  if (!have_count) h.counts.assign(h.fields.size(), 1);
  if (h.counts.size() != h.fields.size()) {
    throw InputError(path, "COUNT", "not one entry per field");
  }
  if (h.width < 0) throw InputError(path, "WIDTH", "missing");
  const auto limit = static_cast<long>(kMaxDepthPixels);
  if (h.points > limit) {
    throw InputError(
        path, "POINTS",
        std::to_string(h.points) + " points, more than the limit of " + std::to_string(limit));
  }
  if (static_cast<long>(h.width) * h.height > limit) {
    throw InputError(path, "WIDTH",
                     "WIDTH x HEIGHT = " + std::to_string(h.width) + " x " +
                         std::to_string(h.height) + " points, more than the limit of " +
                         std::to_string(limit));
  }
  if (h.points < 0) h.points = static_cast<long>(h.width) * h.height;
  if (h.points != static_cast<long>(h.width) * h.height) {
    throw InputError(path, "POINTS",
                     std::to_string(h.points) + " != WIDTH x HEIGHT = " +
                         std::to_string(static_cast<long>(h.width) * h.height));
  }
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    if (h.types[i] == 'F' && h.sizes[i] != 4 && h.sizes[i] != 8) {
      throw InputError(path, "SIZE", "field " + h.fields[i] + " of type F must have size 4 or 8");
    }
  }
  h.body_offset = pos;
  return h;
}

double decodeValue(const unsigned char* p, char type, int size) {
  switch (type) {
    case 'F':
      if (size == 4) {
        float f;
        std::memcpy(&f, p, 4);
        return f;
      }
      {
        double d;
        std::memcpy(&d, p, 8);
        return d;
      }
    case 'I':
      switch (size) {
        case 1: {
          int8_t v;
          std::memcpy(&v, p, 1);
          return v;
        }
        case 2: {
          int16_t v;
          std::memcpy(&v, p, 2);
          return v;
        }
        case 4: {
          int32_t v;
          std::memcpy(&v, p, 4);
          return v;
        }
        default: {
          int64_t v;
          std::memcpy(&v, p, 8);
          return static_cast<double>(v);
        }
      }
    default:
      switch (size) {
        case 1:
          return *p;
        case 2: {
          uint16_t v;
          std::memcpy(&v, p, 2);
          return v;
        }
        case 4: {
          uint32_t v;
          std::memcpy(&v, p, 4);
          return v;
        }
        default: {
          uint64_t v;
          std::memcpy(&v, p, 8);
          return static_cast<double>(v);
        }
      }
  }
}

struct PcdCloud {
  PcdHeader header;
  std::vector<float> x, y, z;  // one per point, NaN when absent
  std::vector<double> extra;   // the first element of `extra_field` per point, when asked
};

// What the header promises, checked against the file's size and the limits before the body
// is read or anything is allocated for it: one point within kMaxPcdPointBytes, a body long
// enough for POINTS points (at least two characters a value in ASCII), and binary_compressed
// sizes that fit the file, kMaxPcdBytes and LZF's largest expansion (under 100 times).
// `head` is the file's first bytes (at least the header and the 8 bytes after it, if any).
void checkPcdBody(const std::string& path, const PcdHeader& h, std::uintmax_t file_size,
                  const std::string& head) {
  std::size_t point_size = 0, elems_per_point = 0;
  for (std::size_t f = 0; f < h.fields.size(); ++f) {
    point_size += static_cast<std::size_t>(h.sizes[f]) * h.counts[f];
    elems_per_point += h.counts[f];
    if (point_size > kMaxPcdPointBytes) {
      throw InputError(path, "COUNT",
                       "a point takes more than " + std::to_string(kMaxPcdPointBytes) +
                           " bytes (SIZE x COUNT summed over the fields)");
    }
  }
  const std::uintmax_t n = static_cast<std::uintmax_t>(h.points);
  const std::uintmax_t body = file_size - std::min<std::uintmax_t>(file_size, h.body_offset);
  if (h.data == PcdData::kAscii) {
    const std::uintmax_t need = n * elems_per_point * 2;
    if (need > body + 1) {
      throw InputError(path, "DATA",
                       "truncated ascii body: " + std::to_string(n) + " points of " +
                           std::to_string(elems_per_point) + " values need at least " +
                           std::to_string(need - 1) + " bytes, the file has " +
                           std::to_string(body) + " after the header");
    }
    return;
  }
  const std::uintmax_t need = n * point_size;
  if (h.data == PcdData::kBinary) {
    if (body < need) {
      throw InputError(path, "DATA",
                       "truncated binary body: " + std::to_string(body) + " bytes, " +
                           std::to_string(need) + " needed for POINTS " + std::to_string(n));
    }
    return;
  }
  if (body < 8 || head.size() < h.body_offset + 8) {
    throw InputError(path, "DATA", "truncated binary_compressed body (no sizes)");
  }
  uint32_t compressed = 0, uncompressed = 0;
  std::memcpy(&compressed, head.data() + h.body_offset, 4);
  std::memcpy(&uncompressed, head.data() + h.body_offset + 4, 4);
  if (uncompressed != need) {
    throw InputError(path, "DATA",
                     "uncompressed size " + std::to_string(uncompressed) +
                         " != " + std::to_string(need) + " for POINTS " + std::to_string(n));
  }
  if (uncompressed > kMaxPcdBytes) {
    throw InputError(path, "DATA",
                     "uncompressed size " + std::to_string(uncompressed) +
                         " bytes, more than the limit of " + std::to_string(kMaxPcdBytes));
  }
  if (body - 8 < compressed) {
    throw InputError(path, "DATA",
                     "truncated binary_compressed body: " + std::to_string(body - 8) +
                         " bytes, header says " + std::to_string(compressed));
  }
  if (std::uintmax_t{uncompressed} > 100 * std::uintmax_t{compressed} + 1024) {
    throw InputError(path, "DATA",
                     "uncompressed size " + std::to_string(uncompressed) + " cannot come from " +
                         std::to_string(compressed) +
                         " compressed bytes (LZF expands less than 100 times)");
  }
}

// Decodes x, y, z and, when `extra_field` is not empty, that field too (whose absence is an
// error naming it).
PcdCloud readPcdCloud(const std::string& path, const std::string& extra_field = "") {
  // The header is read and checked against the file's size first, so a header that lies is
  // refused before the body is read or anything is allocated for it.
  const std::uintmax_t file_size = checkedFileSize(path, kMaxPcdBytes, "a PCD file");
  const std::string head = readFilePrefix(path, kMaxPcdHeaderBytes + 8);
  const PcdHeader checked = parsePcdHeader(path, head.substr(0, kMaxPcdHeaderBytes));
  checkPcdBody(path, checked, file_size, head);
  const std::string bytes = readFile(path, kMaxPcdBytes);
  PcdCloud cloud;
  cloud.header = parsePcdHeader(path, bytes);
  const PcdHeader& h = cloud.header;
  const std::size_t n = static_cast<std::size_t>(h.points);

  // Which field (and its first element) holds x, y and z.
  int xyz_field[3] = {-1, -1, -1};
  const char* names[3] = {"x", "y", "z"};
  for (std::size_t f = 0; f < h.fields.size(); ++f) {
    for (int a = 0; a < 3; ++a) {
      if (h.fields[f] == names[a]) xyz_field[a] = static_cast<int>(f);
    }
  }
  for (int a = 0; a < 3; ++a) {
    if (xyz_field[a] < 0)
      throw InputError(path, "FIELDS", std::string("no field '") + names[a] + "'");
  }
  int extra = -1;
  if (!extra_field.empty()) {
    for (std::size_t f = 0; f < h.fields.size(); ++f) {
      if (h.fields[f] == extra_field) extra = static_cast<int>(f);
    }
    if (extra < 0) {
      std::string present;
      for (const auto& f : h.fields) present += (present.empty() ? "" : " ") + f;
      throw InputError(path, extra_field,
                       "no field '" + extra_field + "' in FIELDS (" + present + ")");
    }
  }
  std::vector<std::size_t> offset(h.fields.size());  // byte offset inside a point
  std::vector<std::size_t> elems_before(h.fields.size());
  std::size_t point_size = 0, elems_per_point = 0;
  for (std::size_t f = 0; f < h.fields.size(); ++f) {
    offset[f] = point_size;
    elems_before[f] = elems_per_point;
    point_size += static_cast<std::size_t>(h.sizes[f]) * h.counts[f];
    elems_per_point += h.counts[f];
  }
  // Every point takes at least a byte of the body (LZF expands at most ~90 times), so a
  // header that claims more points than the file can hold is refused before allocating.
  const std::size_t body_bytes = bytes.size() - h.body_offset;
  const double max_points = h.data == PcdData::kBinaryCompressed ? 100.0 * body_bytes + 1024.0
                                                                 : static_cast<double>(body_bytes);
  if (static_cast<double>(n) > max_points) {
    throw InputError(path, "POINTS",
                     std::to_string(n) + " points cannot fit in a body of " +
                         std::to_string(body_bytes) + " bytes (truncated file?)");
  }
  std::vector<float>* dest[3] = {&cloud.x, &cloud.y, &cloud.z};
  for (auto* d : dest) d->assign(n, std::numeric_limits<float>::quiet_NaN());
  if (extra >= 0) cloud.extra.assign(n, std::numeric_limits<double>::quiet_NaN());

  if (h.data == PcdData::kAscii) {
    // One point a line: a line with more or fewer values than the fields hold (ragged points)
    // would shift every later value into the wrong field.
    const char* at = bytes.data() + h.body_offset;
    const char* const end = bytes.data() + bytes.size();
    const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
    std::string tok;
    for (std::size_t i = 0; i < n; ++i) {
      while (at < end && (blank(*at) || *at == '\n')) ++at;  // blank lines between points
      if (at == end) {
        throw InputError(path, "DATA",
                         "truncated ascii body: point " + std::to_string(i) + " of " +
                             std::to_string(n) + " is missing");
      }
      for (std::size_t e = 0; e < elems_per_point; ++e) {
        while (at < end && blank(*at)) ++at;
        const char* start = at;
        while (at < end && !blank(*at) && *at != '\n') ++at;
        if (at == start) {
          throw InputError(path, "DATA",
                           std::string(at == end ? "truncated ascii body: " : "ragged points: ") +
                               "point " + std::to_string(i) + " of " + std::to_string(n) + " has " +
                               std::to_string(e) + " values, the fields hold " +
                               std::to_string(elems_per_point));
        }
        tok.assign(start, at);
        for (int a = 0; a < 3; ++a) {
          if (e == elems_before[xyz_field[a]]) {
            (*dest[a])[i] = static_cast<float>(parseDouble(path, h.fields[xyz_field[a]], tok));
          }
        }
        if (extra >= 0 && e == elems_before[extra]) {
          cloud.extra[i] = parseDouble(path, h.fields[extra], tok);
        }
      }
      while (at < end && blank(*at)) ++at;
      if (at < end && *at != '\n') {
        throw InputError(path, "DATA",
                         "ragged points: point " + std::to_string(i) + " of " + std::to_string(n) +
                             " has more than the " + std::to_string(elems_per_point) +
                             " values the fields hold");
      }
    }
    return cloud;
  }

  const auto* body = reinterpret_cast<const unsigned char*>(bytes.data()) + h.body_offset;
  const std::size_t body_size = bytes.size() - h.body_offset;
  const std::size_t need = n * point_size;
  if (h.data == PcdData::kBinary) {
    if (body_size < need) {
      throw InputError(path, "DATA",
                       "truncated binary body: " + std::to_string(body_size) + " bytes, " +
                           std::to_string(need) + " needed for POINTS " + std::to_string(n));
    }
    for (std::size_t i = 0; i < n; ++i) {
      for (int a = 0; a < 3; ++a) {
        const int f = xyz_field[a];
        (*dest[a])[i] = static_cast<float>(
            decodeValue(body + i * point_size + offset[f], h.types[f], h.sizes[f]));
      }
      if (extra >= 0) {
        cloud.extra[i] =
            decodeValue(body + i * point_size + offset[extra], h.types[extra], h.sizes[extra]);
      }
    }
    return cloud;
  }

  // binary_compressed: uint32 compressed size, uint32 uncompressed size, LZF data; the
  // decompressed block holds each field for all points in turn (structure of arrays).
  if (body_size < 8) throw InputError(path, "DATA", "truncated binary_compressed body (no sizes)");
  uint32_t compressed = 0, uncompressed = 0;
  std::memcpy(&compressed, body, 4);
  std::memcpy(&uncompressed, body + 4, 4);
  if (uncompressed != need) {
    throw InputError(path, "DATA",
                     "uncompressed size " + std::to_string(uncompressed) +
                         " != " + std::to_string(need) + " for POINTS " + std::to_string(n));
  }
  if (body_size - 8 < compressed) {
    throw InputError(path, "DATA",
                     "truncated binary_compressed body: " + std::to_string(body_size - 8) +
                         " bytes, header says " + std::to_string(compressed));
  }
  std::vector<unsigned char> raw(std::max<std::size_t>(need, 1));
  if (need > 0) {
    const unsigned int got = lzf_decompress(body + 8, compressed, raw.data(), uncompressed);
    if (got != uncompressed) {
      throw InputError(path, "DATA",
                       "corrupt LZF data: decompressed " + std::to_string(got) + " of " +
                           std::to_string(uncompressed) + " bytes");
    }
  }
  for (int a = 0; a < 3; ++a) {
    const int f = xyz_field[a];
    const std::size_t stride = static_cast<std::size_t>(h.sizes[f]) * h.counts[f];
    const unsigned char* block = raw.data() + n * offset[f];
    for (std::size_t i = 0; i < n; ++i) {
      (*dest[a])[i] = static_cast<float>(decodeValue(block + i * stride, h.types[f], h.sizes[f]));
    }
  }
  if (extra >= 0) {
    const std::size_t stride = static_cast<std::size_t>(h.sizes[extra]) * h.counts[extra];
    const unsigned char* block = raw.data() + n * offset[extra];
    for (std::size_t i = 0; i < n; ++i) {
      cloud.extra[i] = decodeValue(block + i * stride, h.types[extra], h.sizes[extra]);
    }
  }
  return cloud;
}

Pose viewpointPose(const std::string& path, const double* vp) {
  Eigen::Quaterniond q(vp[3], vp[4], vp[5], vp[6]);
  if (!(q.norm() > 1e-12) || !std::isfinite(q.norm())) {
    throw InputError(path, "VIEWPOINT", "quaternion is zero or not finite");
  }
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(vp[i])) throw InputError(path, "VIEWPOINT", "translation not finite");
  }
  Pose pose = Pose::Identity();
  pose.linear() = q.normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d(vp[0], vp[1], vp[2]);
  return pose;
}

// Least squares for value = f * a + c over the pairs; false when degenerate.
bool fitLine(double s_a, double s_aa, double s_v, double s_av, double count, double* f, double* c) {
  const double det = count * s_aa - s_a * s_a;
  if (!(std::abs(det) > 1e-12 * std::max(1.0, count * s_aa))) return false;
  *f = (count * s_av - s_a * s_v) / det;
  *c = (s_v - *f * s_a) / count;
  return std::isfinite(*f) && std::isfinite(*c);
}

// PNG through libpng: a depth map is one 16-bit grey channel, which is all the codec must
// carry. libpng reports errors by longjmp, so the functions that call it hold no object with
// a destructor and keep their buffers in plain pointers freed on both paths.
struct PngIo {
  const unsigned char* data = nullptr;  // reading: the file's bytes
  size_t size = 0;
  size_t at = 0;
  std::string* out = nullptr;  // writing
  char message[200] = {0};
};

void pngError(png_structp png, png_const_charp message) {
  auto* io = static_cast<PngIo*>(png_get_error_ptr(png));
  std::snprintf(io->message, sizeof(io->message), "%s", message);
  png_longjmp(png, 1);
}
void pngWarning(png_structp, png_const_charp) {}

void pngRead(png_structp png, png_bytep into, png_size_t count) {
  auto* io = static_cast<PngIo*>(png_get_io_ptr(png));
  if (count > io->size - io->at) png_error(png, "the file ends inside the image data");
  std::memcpy(into, io->data + io->at, count);
  io->at += count;
}

void pngWrite(png_structp png, png_bytep from, png_size_t count) {
  auto* io = static_cast<PngIo*>(png_get_io_ptr(png));
  try {
    io->out->append(reinterpret_cast<const char*>(from), count);
  } catch (const std::bad_alloc&) {
    png_error(png, "out of memory");
  }
}
void pngFlush(png_structp) {}

struct DecodedPng {
  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, channels = 0;
  uint16_t* pixels = nullptr;  // malloc'ed; only for one 16-bit channel
};

// False with io->message when the data does not decode. Other formats come back with their
// size, depth and channels and no pixels, for the caller to name what is wrong.
bool decodePng(PngIo* io, DecodedPng* out) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, io, pngError, pngWarning);
  if (png == nullptr) return false;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return false;
  }
  png_bytep* volatile rows = nullptr;
  if (setjmp(png_jmpbuf(png))) {
    std::free(rows);
    std::free(out->pixels);
    out->pixels = nullptr;
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_read_fn(png, io, pngRead);
  png_read_info(png, info);
  out->width = png_get_image_width(png, info);
  out->height = png_get_image_height(png, info);
  out->bit_depth = png_get_bit_depth(png, info);
  out->channels = png_get_channels(png, info);
  if (out->bit_depth == 16 && out->channels == 1 && out->width > 0 && out->height > 0) {
    png_set_swap(png);  // PNG stores 16-bit samples big-endian
    png_set_interlace_handling(png);
    png_read_update_info(png, info);
    out->pixels = static_cast<uint16_t*>(
        std::malloc(static_cast<size_t>(out->width) * out->height * sizeof(uint16_t)));
    rows = static_cast<png_bytep*>(std::malloc(out->height * sizeof(png_bytep)));
    if (out->pixels == nullptr || rows == nullptr) png_error(png, "out of memory");
    for (png_uint_32 v = 0; v < out->height; ++v) {
      rows[v] = reinterpret_cast<png_bytep>(out->pixels + static_cast<size_t>(v) * out->width);
    }
    png_read_image(png, rows);
    png_read_end(png, nullptr);
  }
  std::free(rows);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

// One 16-bit grey channel, rows of `width` samples, into io->out; false with io->message.
bool encodePng(const uint16_t* pixels, png_uint_32 width, png_uint_32 height, PngIo* io) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, io, pngError, pngWarning);
  if (png == nullptr) return false;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, io, pngWrite, pngFlush);
  // Fast and small for depth maps: large flat regions compress well as runs.
  png_set_compression_level(png, 1);
  png_set_compression_strategy(png, Z_RLE);
  png_set_IHDR(png, info, width, height, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_set_swap(png);
  for (png_uint_32 v = 0; v < height; ++v) {
    png_write_row(png, reinterpret_cast<png_const_bytep>(pixels + static_cast<size_t>(v) * width));
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

DepthMap readDepthPng(const std::string& png_path, const std::string& camera_json_path,
                      const DepthReadOptions& options) {
  BopCamera bop = readBopCamera(camera_json_path, options);
  if (!bop.has_pose) {
    // BOP's files often carry no extrinsics: the caller's frame (the scene's range finder),
    // or the camera's own.
    bop.camera.pose = options.camera_in_world.value_or(Pose::Identity());
  }
  if (checkedFileSize(png_path, kMaxDepthPngBytes, "a depth PNG") == 0) {
    throw InputError(png_path, "", "empty file, not a PNG image");
  }
  checkDepthPngHeader(png_path, camera_json_path, bop.camera, !bop.has_size);
  const std::string bytes = readFile(png_path, kMaxDepthPngBytes);
  if (bytes.empty()) throw InputError(png_path, "", "empty file, not a PNG image");
  PngIo io;
  io.data = reinterpret_cast<const unsigned char*>(bytes.data());
  io.size = bytes.size();
  DecodedPng image;
  // The header was checked above, so what does not decode is the data after it.
  if (!decodePng(&io, &image)) {
    // libpng's own words (io.message) name a chunk or a zlib state, not what the user did.
    throw InputError(png_path, "image data", "does not decode (truncated or corrupt PNG)");
  }
  const std::unique_ptr<uint16_t, decltype(&std::free)> pixels(image.pixels, &std::free);
  if (image.channels != 1) {
    throw InputError(
        png_path, "channels",
        std::to_string(image.channels) + " channels; a depth map is a single-channel 16-bit image");
  }
  if (image.bit_depth != 16) {
    throw InputError(png_path, "bit depth",
                     std::string(image.bit_depth == 8 ? "8-bit" : "non-16-bit") +
                         " image; a depth map is a single-channel 16-bit image");
  }
  const CameraModel& cam = bop.camera;
  if (static_cast<int64_t>(image.width) != cam.width) {
    throw InputError(png_path, "width",
                     "image is " + std::to_string(image.width) + " pixels wide, " +
                         camera_json_path + " says width " + std::to_string(cam.width));
  }
  if (static_cast<int64_t>(image.height) != cam.height) {
    throw InputError(png_path, "height",
                     "image is " + std::to_string(image.height) + " pixels high, " +
                         camera_json_path + " says height " + std::to_string(cam.height));
  }
  DepthMap map(cam);
  const double to_metres = bop.depth_scale / 1000.0;
  for (int v = 0; v < cam.height; ++v) {
    const uint16_t* row = pixels.get() + static_cast<size_t>(v) * cam.width;
    for (int u = 0; u < cam.width; ++u) map.at(u, v) = static_cast<float>(row[u] * to_metres);
  }
  if (map.validCount() == 0) {
    throw InputError(png_path, "depth", "has no valid pixels (every value is 0)");
  }
  return map;
}

void writeDepthPng(const DepthMap& map, const std::string& png_path,
                   const std::string& camera_json_path, double depth_scale) {
  if (!(depth_scale > 0.0) || !std::isfinite(depth_scale)) {
    throw InputError(png_path, "depth_scale", "must be > 0, got " + shortNumber(depth_scale, 12));
  }
  const CameraModel& cam = map.camera();
  if (cam.width <= 0 || cam.height <= 0 ||
      map.data().size() != static_cast<std::size_t>(cam.width) * cam.height) {
    throw InputError(png_path, "width", "depth map has no pixels or a size unlike its camera");
  }
  std::vector<uint16_t> image(static_cast<size_t>(cam.width) * cam.height);
  const double max_mm = 65535.0 * depth_scale;
  for (int v = 0; v < cam.height; ++v) {
    uint16_t* row = image.data() + static_cast<size_t>(v) * cam.width;
    for (int u = 0; u < cam.width; ++u) {
      const double d = map.at(u, v);
      if (!std::isfinite(d) || d < 0.0) {
        throw InputError(png_path, "depth",
                         "pixel (" + std::to_string(u) + ", " + std::to_string(v) + ") is " +
                             shortNumber(d, 12) + "; depths must be finite and >= 0");
      }
      const double units = std::round(d * 1000.0 / depth_scale);
      if (units > 65535.0) {
        throw InputError(png_path, "depth",
                         "pixel (" + std::to_string(u) + ", " + std::to_string(v) + ") depth " +
                             shortNumber(d * 1000.0, 12) + " mm exceeds 65535 x depth_scale = " +
                             shortNumber(max_mm, 12) + " mm");
      }
      row[u] = static_cast<uint16_t>(units);
    }
  }
  std::string png;
  PngIo io;
  io.out = &png;
  if (!encodePng(image.data(), static_cast<png_uint_32>(cam.width),
                 static_cast<png_uint_32>(cam.height), &io)) {
    throw InputError(png_path, "", std::string("libpng could not encode the PNG: ") + io.message);
  }

  const Pose w2c = cam.pose.inverse();
  const Eigen::Matrix3d& r = w2c.linear();
  Json doc;
  doc["cam_K"] = toJson(std::vector<double>{cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1});
  doc["depth_scale"] = depth_scale;
  doc["cam_R_w2c"] = toJson(std::vector<double>{r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1),
                                                r(1, 2), r(2, 0), r(2, 1), r(2, 2)});
  doc["cam_t_w2c"] = toJson(Eigen::Vector3d(w2c.translation() * 1000.0));
  doc["width"] = cam.width;
  doc["height"] = cam.height;
  doc["min_range"] = cam.min_range;
  doc["max_range"] = cam.max_range;
  std::string json_text;
  try {
    json_text = formatJson(doc);
  } catch (const std::invalid_argument& e) {
    throw InputError(camera_json_path, "", std::string("camera not finite: ") + e.what());
  }
  // Both or neither: a new map beside the old map's camera would be read with the wrong pose.
  writeFilesAtomically({{png_path, png}, {camera_json_path, json_text}});
}

DepthMap readPcd(const std::string& path, const CameraModel* camera_hint) {
  const PcdCloud cloud = readPcdCloud(path);
  const PcdHeader& h = cloud.header;
  if (h.height <= 1) {
    throw InputError(path, "HEIGHT",
                     "cloud is unorganized (WIDTH " + std::to_string(h.width) + ", HEIGHT " +
                         std::to_string(h.height) + "); a depth map needs HEIGHT > 1");
  }
  CameraModel cam;
  if (camera_hint) {
    cam = *camera_hint;
    if (cam.width != h.width || cam.height != h.height) {
      throw InputError(path, "WIDTH",
                       "cloud is " + std::to_string(h.width) + " x " + std::to_string(h.height) +
                           ", the camera hint " + std::to_string(cam.width) + " x " +
                           std::to_string(cam.height));
    }
  }
  cam.width = h.width;
  cam.height = h.height;
  const Pose viewpoint = viewpointPose(path, h.viewpoint);  // validated even with a hint

  // Some writers (PCL's own sample captures among them) store the cloud in a frame whose z
  // points backwards (y up, z towards the viewer). The sign of z is taken from the majority of
  // points and the signs of x and y from the slopes of the fits below; the optical frame is
  // then diag(sx, sy, sz) of the cloud's frame, which must be a rotation (not a mirror).
  long positive_z = 0, negative_z = 0;
  for (std::size_t i = 0; i < cloud.z.size(); ++i) {
    if (!std::isfinite(cloud.x[i]) || !std::isfinite(cloud.y[i]) || !std::isfinite(cloud.z[i])) {
      continue;
    }
    if (cloud.z[i] > 0) ++positive_z;
    if (cloud.z[i] < 0) ++negative_z;
  }
  if (positive_z + negative_z == 0) {
    throw InputError(path, "DATA", "has no valid pixels (every point is NaN or at z = 0)");
  }
  const double sz = negative_z > positive_z ? -1.0 : 1.0;

  // Sums for the two independent fits u = fx a + cx (a = x/|z|), v = fy b + cy (b = y/|z|).
  double n = 0, s_a = 0, s_aa = 0, s_u = 0, s_au = 0, s_b = 0, s_bb = 0, s_v = 0, s_bv = 0;
  double z_min = std::numeric_limits<double>::infinity(), z_max = 0.0;
  std::vector<float> depth(cloud.z.size(), 0.0f);
  for (int v = 0; v < h.height; ++v) {
    for (int u = 0; u < h.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * h.width + u;
      const double x = cloud.x[i], y = cloud.y[i], z = sz * cloud.z[i];
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) || !(z > 0.0)) continue;
      depth[i] = static_cast<float>(z);
      z_min = std::min(z_min, z);
      z_max = std::max(z_max, z);
      const double a = x / z, b = y / z;
      n += 1;
      s_a += a, s_aa += a * a, s_u += u, s_au += a * u;
      s_b += b, s_bb += b * b, s_v += v, s_bv += b * v;
    }
  }
  double fx = 0, cx = 0, fy = 0, cy = 0;
  if (!fitLine(s_a, s_aa, s_u, s_au, n, &fx, &cx) || !fitLine(s_b, s_bb, s_v, s_bv, n, &fy, &cy) ||
      fx == 0.0 || fy == 0.0) {
    throw InputError(path, "DATA",
                     "cannot relate the points to their pixels (too few or degenerate valid "
                     "points)");
  }
  const double sx = fx > 0 ? 1.0 : -1.0, sy = fy > 0 ? 1.0 : -1.0;
  if (sx * sy * sz < 0) {
    throw InputError(path, "DATA",
                     "the points are mirrored relative to their pixel grid (x, y, z signs " +
                         shortNumber(sx, 12) + ", " + shortNumber(sy, 12) + ", " +
                         shortNumber(sz, 12) + ")");
  }
  if (!camera_hint) {
    // u = fx x/|z| + cx = |fx| (sx x)/|z| + cx: the centre does not change with the sign.
    cam.fx = std::abs(fx), cam.cx = cx;
    cam.fy = std::abs(fy), cam.cy = cy;
    cam.min_range = std::min(cam.min_range, z_min);
    cam.max_range = std::max(cam.max_range, z_max);
  }
  Pose flip = Pose::Identity();
  flip.linear() = Eigen::Vector3d(sx, sy, sz).asDiagonal();
  // The hint's pose already is the optical frame in the world; otherwise the file's VIEWPOINT
  // is the cloud frame, and the optical frame sits in it as the flip.
  if (!camera_hint) cam.pose = viewpoint * flip;
  DepthMap map(cam);
  map.data() = std::move(depth);
  return map;
}

std::vector<Eigen::Vector3f> readPcdPoints(const std::string& path) {
  const PcdCloud cloud = readPcdCloud(path);
  std::vector<Eigen::Vector3f> points;
  points.reserve(cloud.x.size());
  for (std::size_t i = 0; i < cloud.x.size(); ++i) {
    const Eigen::Vector3f p(cloud.x[i], cloud.y[i], cloud.z[i]);
    if (p.allFinite()) points.push_back(p);
  }
  return points;
}

std::vector<double> readPcdField(const std::string& path, const std::string& field) {
  return readPcdCloud(path, field).extra;
}

}  // namespace handey
