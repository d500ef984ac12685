// Writes the fuzz targets' binary seeds from the bundled models (scripts/fuzz-corpus.sh runs
// it): every part mesh as binary STL, OBJ and PLY (ASCII and binary), small depth maps of the
// Figure-1 workcell as 16-bit PNG + camera JSON, and organized and unorganized PCD clouds of
// them in the three encodings.
//
//   handey_fuzz_make_seeds MODELS_DIR OUT_DIR   (writes OUT_DIR/<target>/...)

#include <liblzf/lzf.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "core/geometry/polyhedron.hpp"
#include "core/perception/depth_io.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"

namespace fs = std::filesystem;

namespace handey {
namespace {

void writeBytes(const fs::path& path, const std::string& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

template <class T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

std::string binaryStl(const Polyhedron& mesh) {
  std::string out(80, '\0');
  std::memcpy(out.data(), "handey fuzz seed", 16);
  put<uint32_t>(out, static_cast<uint32_t>(mesh.triangles().size()));
  for (const auto& t : mesh.triangles()) {
    const Eigen::Vector3d& a = mesh.vertices()[t[0]];
    const Eigen::Vector3d& b = mesh.vertices()[t[1]];
    const Eigen::Vector3d& c = mesh.vertices()[t[2]];
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    for (const Eigen::Vector3d* v : {&n, &a, &b, &c}) {
      for (int k = 0; k < 3; ++k) put<float>(out, static_cast<float>((*v)[k]));
    }
    put<uint16_t>(out, 0);
  }
  return out;
}

std::string obj(const Polyhedron& mesh) {
  std::ostringstream out;
  out.precision(9);
  out << "# handey fuzz seed\no part\n";
  for (const auto& v : mesh.vertices())
    out << "v " << v.x() << " " << v.y() << " " << v.z() << "\n";
  for (const auto& t : mesh.triangles()) {
    out << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  }
  return out.str();
}

std::string ply(const Polyhedron& mesh, bool binary) {
  std::ostringstream head;
  head << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\n"
       << "comment handey fuzz seed\n"
       << "element vertex " << mesh.vertices().size() << "\n"
       << "property float x\nproperty float y\nproperty float z\n"
       << "element face " << mesh.triangles().size() << "\n"
       << "property list uchar int vertex_indices\nend_header\n";
  std::string out = head.str();
  if (binary) {
    for (const auto& v : mesh.vertices()) {
      for (int k = 0; k < 3; ++k) put<float>(out, static_cast<float>(v[k]));
    }
    for (const auto& t : mesh.triangles()) {
      put<uint8_t>(out, 3);
      for (int k = 0; k < 3; ++k) put<int32_t>(out, t[k]);
    }
    return out;
  }
  std::ostringstream body;
  body.precision(9);
  for (const auto& v : mesh.vertices()) body << v.x() << " " << v.y() << " " << v.z() << "\n";
  for (const auto& t : mesh.triangles()) body << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  return out + body.str();
}

CameraModel scaledCamera(const Scene& scene, int width) {
  CameraModel c = CameraModel::fromRangeFinder(scene.range_finder);
  const double s = static_cast<double>(width) / c.width;
  c.width = width;
  c.height = static_cast<int>(std::lround(c.height * s));
  c.fx *= s;
  c.fy *= s;
  c.cx = (c.cx + 0.5) * s - 0.5;
  c.cy = (c.cy + 0.5) * s - 0.5;
  return c;
}

enum class Encoding { kAscii, kBinary, kCompressed };

// x y z (float) in the optical frame, NaN for no return; with `extras` also rgb (U4) and
// label (I2) so that readers skip fields and readPcdField finds one.
std::string pcd(const DepthMap& map, Encoding encoding, bool extras, bool organized) {
  std::vector<Eigen::Vector3f> points;
  for (int v = 0; v < map.height(); ++v) {
    for (int u = 0; u < map.width(); ++u) {
      if (map.valid(u, v)) {
        points.push_back(map.pointCamera(u, v).cast<float>());
      } else if (organized) {
        points.push_back(Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
      }
    }
  }
  if (!organized && points.size() > 40) points.resize(40);
  const std::size_t n = points.size();
  std::ostringstream head;
  head << "# .PCD v0.7 - handey fuzz seed\nVERSION 0.7\n";
  if (extras) {
    head << "FIELDS x y z rgb label\nSIZE 4 4 4 4 2\nTYPE F F F U I\nCOUNT 1 1 1 1 1\n";
  } else {
    head << "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  }
  head << "WIDTH " << (organized ? map.width() : static_cast<int>(n)) << "\nHEIGHT "
       << (organized ? map.height() : 1) << "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA "
       << (encoding == Encoding::kAscii    ? "ascii"
           : encoding == Encoding::kBinary ? "binary"
                                           : "binary_compressed")
       << "\n";
  std::string out = head.str();
  const auto rgb = [](std::size_t i) { return static_cast<uint32_t>(0x203040u + 97u * i); };
  const auto label = [](std::size_t i) { return static_cast<int16_t>(i % 5); };
  if (encoding == Encoding::kAscii) {
    std::ostringstream body;
    body.precision(9);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3f& p = points[i];
      for (int k = 0; k < 3; ++k) {
        if (std::isnan(p[k]))
          body << "nan";
        else
          body << p[k];
        body << (k < 2 || extras ? " " : "");
      }
      if (extras) body << rgb(i) << " " << label(i);
      body << "\n";
    }
    return out + body.str();
  }
  if (encoding == Encoding::kBinary) {
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) put<float>(out, points[i][k]);
      if (extras) {
        put<uint32_t>(out, rgb(i));
        put<int16_t>(out, label(i));
      }
    }
    return out;
  }
  // binary_compressed: each field for all points in turn, LZF-compressed, behind the sizes.
  std::string raw;
  for (int k = 0; k < 3; ++k) {
    for (std::size_t i = 0; i < n; ++i) put<float>(raw, points[i][k]);
  }
  if (extras) {
    for (std::size_t i = 0; i < n; ++i) put<uint32_t>(raw, rgb(i));
    for (std::size_t i = 0; i < n; ++i) put<int16_t>(raw, label(i));
  }
  std::vector<char> packed(raw.size() * 2 + 64);
  const unsigned int size = lzf_compress(raw.data(), static_cast<unsigned int>(raw.size()),
                                         packed.data(), static_cast<unsigned int>(packed.size()));
  if (size == 0) throw std::runtime_error("lzf_compress failed");
  put<uint32_t>(out, size);
  put<uint32_t>(out, static_cast<uint32_t>(raw.size()));
  return out + std::string(packed.data(), size);
}

int run(const fs::path& models, const fs::path& out) {
  int written = 0;
  const auto write = [&](const fs::path& path, const std::string& bytes) {
    writeBytes(path, bytes);
    ++written;
  };
  for (const auto& entry : fs::directory_iterator(models / "parts")) {
    if (entry.path().extension() != ".stl") continue;
    const Polyhedron mesh = Polyhedron::loadMesh(entry.path().string());
    const std::string stem = entry.path().stem().string();
    write(out / "mesh_stl" / (stem + ".binary.stl"), binaryStl(mesh));
    write(out / "mesh_obj" / (stem + ".obj"), obj(mesh));
    write(out / "mesh_ply" / (stem + ".ascii.ply"), ply(mesh, false));
    write(out / "mesh_ply" / (stem + ".binary.ply"), ply(mesh, true));
  }

  const Scene scene = loadScene((models / "scenes" / "figure1.scene.json").string());
  RangeSimOptions options;
  options.seed = 7;
  // The depth_png target's fixed camera is 64 x 48, so these PNGs pass its size check.
  const DepthMap small = renderDepth(scene, scaledCamera(scene, 64), options);
  const fs::path png_dir = out / "depth_png";
  const fs::path camera_dir = out / "depth_camera";
  fs::create_directories(png_dir);
  fs::create_directories(camera_dir);
  writeDepthPng(small, (png_dir / "figure1_64x48.png").string(),
                (camera_dir / "figure1_64x48.json").string());
  options.include_clutter = false;
  const DepthMap no_clutter = renderDepth(scene, scaledCamera(scene, 64), options);
  writeDepthPng(no_clutter, (png_dir / "figure1_64x48_no_clutter.png").string(),
                (camera_dir / "figure1_64x48_scale1.json").string(), 1.0);
  written += 4;

  const DepthMap tiny = renderDepth(scene, scaledCamera(scene, 16), options);
  if (tiny.validCount() == 0) throw std::runtime_error("the 16-pixel map has no valid pixel");
  const fs::path pcd_dir = out / "pcd";
  write(pcd_dir / "figure1_16.ascii.pcd", pcd(tiny, Encoding::kAscii, false, true));
  write(pcd_dir / "figure1_16.binary.pcd", pcd(tiny, Encoding::kBinary, false, true));
  write(pcd_dir / "figure1_16.compressed.pcd", pcd(tiny, Encoding::kCompressed, false, true));
  write(pcd_dir / "figure1_16_label.ascii.pcd", pcd(tiny, Encoding::kAscii, true, true));
  write(pcd_dir / "figure1_16_label.binary.pcd", pcd(tiny, Encoding::kBinary, true, true));
  write(pcd_dir / "figure1_16_label.compressed.pcd", pcd(tiny, Encoding::kCompressed, true, true));
  write(pcd_dir / "figure1_points.ascii.pcd", pcd(tiny, Encoding::kAscii, false, false));
  write(pcd_dir / "figure1_points.compressed.pcd", pcd(tiny, Encoding::kCompressed, true, false));
  std::printf("%d seed files written under %s\n", written, out.string().c_str());
  return 0;
}

}  // namespace
}  // namespace handey

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s MODELS_DIR OUT_DIR\n", argv[0]);
    return 2;
  }
  try {
    return handey::run(argv[1], argv[2]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "handey_fuzz_make_seeds: %s\n", e.what());
    return 1;
  }
}
