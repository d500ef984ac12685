// Polyhedron::loadMesh: mesh files through assimp.

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/geometry/mesh_limits.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {
namespace {

std::string tooManyTriangles(std::uintmax_t count) {
  return "has " + std::to_string(count) + " triangles, more than the limit of " +
         std::to_string(kMaxMeshTriangles);
}

bool parseCount(const std::string& text, std::uintmax_t* value) {
  if (text.empty() || text.size() > 19 ||
      !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return false;
  }
  *value = std::stoull(text);
  return true;
}

// Binary STL: an 80-byte header, a uint32 triangle count, 50 bytes a triangle. assimp takes a
// file for binary only when its size matches the count exactly; say what is wrong when it
// does not (a truncated file, a lying count) and refuse a count above the limit.
void checkStlHeader(const std::string& path, std::uintmax_t size) {
  const std::string head = readFilePrefix(path, 84);
  const std::size_t text_start = head.find_first_not_of(" \t\r\n");
  const bool ascii = text_start != std::string::npos && head.compare(text_start, 5, "solid") == 0;
  if (head.size() < 84) {
    if (!ascii) {
      throw InputError(path, "header",
                       "cannot read mesh: " + std::to_string(size) +
                           " bytes are too short for a binary STL (84-byte header), and not an "
                           "ASCII STL ('solid ...')");
    }
    return;
  }
  std::uint32_t count = 0;
  std::memcpy(&count, head.data() + 80, 4);
  const std::uintmax_t expected = 84 + std::uintmax_t{50} * count;
  if (expected == size) {
    if (count > kMaxMeshTriangles)
      throw InputError(path, "triangle count", tooManyTriangles(count));
  } else if (!ascii) {
    throw InputError(path, "triangle count",
                     "cannot read mesh: the binary STL header declares " + std::to_string(count) +
                         " triangles (84 + 50 x " + std::to_string(count) + " = " +
                         std::to_string(expected) + " bytes), the file has " +
                         std::to_string(size) + " bytes (truncated or not an STL)");
  }
}

std::vector<std::string> words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

// PLY: "element NAME COUNT" lines, each followed by its properties, up to "end_header". Every
// element takes at least a byte per property (one for a property-less element) in every
// encoding, so a count the rest of the file cannot hold is refused before assimp allocates
// an instance per element.
void checkPlyHeader(const std::string& path, std::uintmax_t size) {
  const std::string head = readFilePrefix(path, kMaxMeshHeaderBytes);
  const std::size_t end = head.find("end_header");
  if (head.compare(0, 3, "ply") != 0) throw InputError(path, "header", "does not start with 'ply'");
  if (end == std::string::npos) {
    throw InputError(
        path, "header",
        "no 'end_header' within the first " + std::to_string(kMaxMeshHeaderBytes) + " bytes");
  }
  const std::size_t eol = head.find('\n', end);
  const std::uintmax_t header_bytes = eol == std::string::npos ? head.size() : eol + 1;
  const std::uintmax_t body = size - std::min<std::uintmax_t>(size, header_bytes);
  struct Element {
    std::string name;
    std::uintmax_t count = 0;
    std::uintmax_t properties = 0;
  };
  std::vector<Element> elements;
  std::istringstream lines(head.substr(0, end));
  for (std::string line; std::getline(lines, line);) {
    const std::vector<std::string> w = words(line);
    if (w.size() >= 1 && w[0] == "element") {
      Element e;
      if (w.size() != 3 || !parseCount(w[2], &e.count)) {
        throw InputError(
            path, "header",
            "malformed element line '" + line.substr(0, 60) + "' (expected 'element NAME COUNT')");
      }
      e.name = w[1];
      elements.push_back(e);
    } else if (w.size() >= 1 && w[0] == "property" && !elements.empty()) {
      ++elements.back().properties;
    }
  }
  for (const Element& e : elements) {
    if (e.name == "face" && e.count > kMaxMeshTriangles) {
      throw InputError(path, "element face", tooManyTriangles(e.count));
    }
    if (e.count > body / std::max<std::uintmax_t>(1, e.properties)) {
      throw InputError(path, "element " + e.name,
                       "the header declares " + std::to_string(e.count) + " elements of " +
                           std::to_string(e.properties) + " properties, but only " +
                           std::to_string(body) + " bytes follow it (truncated or lying header)");
    }
  }
}

// OFF: a keyword line ("OFF", "COFF", ...), then the vertex, face and edge counts. Each vertex
// and each face takes at least two bytes of text.
void checkOffHeader(const std::string& path, std::uintmax_t size) {
  std::istringstream in(readFilePrefix(path, kMaxMeshHeaderBytes));
  std::vector<std::string> tokens;
  for (std::string line; tokens.size() < 3 && std::getline(in, line);) {
    const std::vector<std::string> w = words(line.substr(0, line.find('#')));
    tokens.insert(tokens.end(), w.begin(), w.end());
  }
  // The keyword may share its line with the counts ("OFF 8 6 0").
  std::uintmax_t vertices = 0, faces = 0;
  if (tokens.size() < 3 || !parseCount(tokens[1], &vertices) || !parseCount(tokens[2], &faces)) {
    throw InputError(path, "header", "expected 'OFF' and the vertex, face and edge counts");
  }
  if (faces > kMaxMeshTriangles) throw InputError(path, "face count", tooManyTriangles(faces));
  if (vertices > size / 2 || faces > size / 2) {
    throw InputError(path, "vertex count",
                     "the header declares " + std::to_string(vertices) + " vertices and " +
                         std::to_string(faces) + " faces, more than a file of " +
                         std::to_string(size) + " bytes can hold (truncated or lying header)");
  }
}

// Counts <instance_node elements in chunks (overlapping by the pattern's length) so that a
// big file is never held whole here.
void checkColladaInstances(const std::string& path) {
  static const std::string kPattern = "<instance_node";
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "cannot open mesh file");
  std::string chunk(std::size_t{1} << 20, '\0');
  std::string carry;
  std::size_t count = 0;
  while (in) {
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    const std::string text = carry + chunk.substr(0, static_cast<std::size_t>(in.gcount()));
    for (std::size_t at = text.find(kPattern); at != std::string::npos;
         at = text.find(kPattern, at + 1)) {
      ++count;
    }
    carry = text.substr(text.size() - std::min(text.size(), kPattern.size() - 1));
  }
  if (count > kMaxColladaNodeInstances) {
    throw InputError(path, "instance_node",
                     std::to_string(count) + " node instances, more than the limit of " +
                         std::to_string(kMaxColladaNodeInstances) +
                         " (each copies a node tree; nested, they multiply)");
  }
}

// assimp 5.2 skips one '\n' right after the line that ends a binary PLY's header, so a body
// whose first byte is 0x0A (x = -0.01f is 0A D7 23 BC) is read a byte off: garbage
// coordinates, a failed assertion that aborts the process, or a crash. For such a file this
// returns its bytes with that line ended by "\r\n" instead (assimp then skips the '\n' of the
// pair and reads the body whole); nothing otherwise.
std::optional<std::string> binaryPlyWithSafeHeaderEnd(const std::string& path) {
  const std::string head = readFilePrefix(path, kMaxMeshHeaderBytes + 1);
  const std::size_t end = head.find("\nend_header");
  if (head.compare(0, 3, "ply") != 0 || end == std::string::npos) return std::nullopt;
  if (head.substr(0, end).find("\nformat binary_") == std::string::npos) return std::nullopt;
  const std::size_t eol = head.find('\n', end + 1);
  if (eol == std::string::npos || eol + 1 >= head.size() || head[eol + 1] != '\n' ||
      head[eol - 1] == '\r') {
    return std::nullopt;
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  std::string out = bytes.str();
  if (!in || out.size() <= eol) throw InputError(path, "", "cannot read mesh file");
  out.insert(eol, 1, '\r');
  return out;
}

// A PLY header is text: keyword lines up to a line that reads "end_header". assimp 5.2 loops
// for ever on a header line holding NUL bytes, so a header with control characters is refused
// before assimp sees it. Checked for any file that starts like a PLY, whatever its extension:
// assimp also picks its reader by the content.
void checkPlyHeaderText(const std::string& path) {
  const std::string head = readFilePrefix(path, kMaxMeshHeaderBytes);
  if (head.compare(0, 3, "ply") != 0) return;
  std::size_t line_start = 0;
  int line = 1;
  for (std::size_t i = 0; i < head.size(); ++i) {
    const auto c = static_cast<unsigned char>(head[i]);
    if (c == '\n' || c == '\r') {
      std::string text = head.substr(line_start, i - line_start);
      while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.pop_back();
      if (text == "end_header") return;
      line_start = i + 1;
      if (c == '\n') ++line;
    } else if (c < 0x20 && c != '\t') {
      throw InputError(path, "header line " + std::to_string(line),
                       "holds the control character " + std::to_string(c) +
                           "; a PLY header is text");
    }
  }
  // No "end_header" line: checkPlyHeader says so for a .ply, and assimp refuses it.
}

// What assimp read, checked before its post-processing runs on it: for a malformed file it
// may return faces whose indices leave their mesh (a PLY whose header names the wrong
// properties), on which its triangulation reads out of bounds and crashes, or primitive-type
// flags that disagree with the faces, on which an assertion aborts the process. The flags are
// recomputed from the faces (fromTriangles checks the coordinates).
void checkImportedMeshes(const std::string& path, aiScene& scene) {
  if (scene.mNumMeshes > 0 && scene.mMeshes == nullptr) {
    throw InputError(path, "", "cannot read mesh: the importer returned no mesh array");
  }
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    aiMesh* mesh = scene.mMeshes[m];
    if (mesh == nullptr) continue;
    const std::string field = "mesh " + std::to_string(m);
    if ((mesh->mNumVertices > 0 && mesh->mVertices == nullptr) ||
        (mesh->mNumFaces > 0 && mesh->mFaces == nullptr)) {
      throw InputError(path, field, "the importer returned a mesh without its vertex or face array");
    }
    unsigned types = 0;
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      const std::string face_field = field + " face " + std::to_string(f);
      if (face.mNumIndices == 0 || face.mIndices == nullptr) {
        throw InputError(path, face_field, "has no vertices");
      }
      for (unsigned k = 0; k < face.mNumIndices; ++k) {
        if (face.mIndices[k] >= mesh->mNumVertices) {
          throw InputError(path, face_field,
                           "refers to vertex " + std::to_string(face.mIndices[k]) +
                               ", the mesh has " + std::to_string(mesh->mNumVertices));
        }
      }
      types |= face.mNumIndices == 1   ? aiPrimitiveType_POINT
               : face.mNumIndices == 2 ? aiPrimitiveType_LINE
               : face.mNumIndices == 3 ? aiPrimitiveType_TRIANGLE
                                       : aiPrimitiveType_POLYGON;
    }
    mesh->mPrimitiveTypes = types | (mesh->mPrimitiveTypes & aiPrimitiveType_NGONEncodingFlag);
  }
}

void checkMeshFile(const std::string& path, std::uintmax_t size) {
  if (size > kMaxMeshFileBytes) {
    throw InputError(path, "",
                     "is " + std::to_string(size) + " bytes, more than the limit of " +
                         std::to_string(kMaxMeshFileBytes) + " for a mesh file");
  }
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  checkPlyHeaderText(path);
  if (ext == ".stl") checkStlHeader(path, size);
  if (ext == ".ply") checkPlyHeader(path, size);
  if (ext == ".off") checkOffHeader(path, size);
  if (ext == ".dae") checkColladaInstances(path);
}

void collectNode(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
                 const Eigen::Vector3d& scale, std::vector<Eigen::Vector3d>& vertices,
                 std::vector<Eigen::Vector3i>& triangles, const std::string& path) {
  const aiMatrix4x4 transform = parent * node.mTransformation;
  // A mirroring node transform turns the winding inside out; undo that per node.
  const bool mirrored = transform.Determinant() * scale.prod() < 0.0;
  for (unsigned m = 0; m < node.mNumMeshes; ++m) {
    if (node.mMeshes[m] >= scene.mNumMeshes) continue;
    const aiMesh* mesh = scene.mMeshes[node.mMeshes[m]];
    if (mesh == nullptr) continue;
    // Counted as they are copied: nodes may instance one mesh many times over.
    if (triangles.size() + mesh->mNumFaces > kMaxMeshTriangles ||
        vertices.size() + mesh->mNumVertices > 3 * kMaxMeshTriangles) {
      throw InputError(path, "triangle count",
                       tooManyTriangles(triangles.size() + mesh->mNumFaces) +
                           " (all meshes of the file, with their instances)");
    }
    const int base = static_cast<int>(vertices.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D p = transform * mesh->mVertices[v];
      vertices.emplace_back(scale.x() * p.x, scale.y() * p.y, scale.z() * p.z);
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines carry no surface
      Eigen::Vector3i tri(base + static_cast<int>(face.mIndices[0]),
                          base + static_cast<int>(face.mIndices[1]),
                          base + static_cast<int>(face.mIndices[2]));
      if (mirrored) std::swap(tri[1], tri[2]);
      triangles.push_back(tri);
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c) {
    if (node.mChildren[c] != nullptr) {
      collectNode(scene, *node.mChildren[c], transform, scale, vertices, triangles, path);
    }
  }
}

}  // namespace

Polyhedron Polyhedron::loadMesh(const std::string& path, double scale) {
  return loadMesh(path, Eigen::Vector3d::Constant(scale));
}

Polyhedron Polyhedron::loadMesh(const std::string& path, const Eigen::Vector3d& scale) {
  if (!scale.allFinite() || (scale.array() == 0.0).any()) {
    throw InputError(path, "scale",
                     "scale must be finite and non-zero, got (" + std::to_string(scale.x()) + ", " +
                         std::to_string(scale.y()) + ", " + std::to_string(scale.z()) + ")");
  }
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path, "", "mesh file does not exist");
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(path, "", "is a directory, not a mesh file");
  }
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError(path, "", "is not a regular file (a device or a pipe?), not a mesh file");
  }
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path, "", "cannot read mesh file: " + ec.message());
  if (size == 0) throw InputError(path, "", "mesh file is empty (0 bytes)");
  checkMeshFile(path, size);

  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  // No aiProcess_JoinIdenticalVertices: fromTriangles welds with a tolerance anyway, and the
  // assimp pass would cost more than the whole face extraction.
  // Read without post-processing, checked (checkImportedMeshes), then triangulated: assimp's
  // triangulation trusts the faces it is given.
  const std::optional<std::string> ply = binaryPlyWithSafeHeaderEnd(path);
  const aiScene* scene = ply ? importer.ReadFileFromMemory(ply->data(), ply->size(), 0, "ply")
                             : importer.ReadFile(path, 0);
  if (scene != nullptr && scene->mRootNode != nullptr) {
    // Assimp made the scene and owns it; it is const only in the interface.
    checkImportedMeshes(path, const_cast<aiScene&>(*scene));
    scene = importer.ApplyPostProcessing(aiProcess_Triangulate | aiProcess_SortByPType);
  }
  if (scene == nullptr || scene->mRootNode == nullptr) {
    const std::string reason = importer.GetErrorString();
    throw InputError(
        path, "", "cannot read mesh: " + (reason.empty() ? std::string("unknown error") : reason));
  }
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  collectNode(*scene, *scene->mRootNode, aiMatrix4x4(), scale, vertices, triangles, path);
  if (triangles.empty()) throw InputError(path, "", "mesh file contains no triangles");
  Polyhedron poly = fromTriangles(vertices, triangles, path);
  if (poly.triangles().empty()) {
    throw InputError(path, "", "mesh file contains only degenerate triangles");
  }
  return poly;
}

}  // namespace handey
