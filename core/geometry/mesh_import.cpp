// Polyhedron::loadMesh: mesh files through assimp.

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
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

// ------------------------------------------------------------------ PLY, checked whole
//
// assimp 5.2's PLY reader trusts its input: NUL bytes in a header line make it loop for ever, a
// property of an unknown type makes it write past a heap block, a misspelt property line makes
// it read the body with the wrong layout (and crash on the faces it then makes up), and a list
// count it reads from the body is allocated as it is (8 GB for a count of 999999978). So a file
// that starts like a PLY, whatever its extension (assimp also picks its reader by the content),
// is read here first: the header line by line, then every element of the body, each list count
// against what the file still holds and every face index against the vertices. Only a file
// that passes reaches assimp.

struct PlyProperty {
  std::string name;
  std::string type;        // the value's, or for a list its items'
  std::string count_type;  // lists only
};
struct PlyElement {
  std::string name;
  std::uintmax_t count = 0;
  std::vector<PlyProperty> properties;
};
struct PlyHeader {
  std::string format;  // ascii, binary_little_endian, binary_big_endian
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;
};

// Bytes of a PLY type, 0 for a name that is not one.
int plyTypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" ||
      t == "float32") {
    return 4;
  }
  if (t == "double" || t == "float64") return 8;
  return 0;
}

bool isPlyFloat(const std::string& t) {
  return t == "float" || t == "float32" || t == "double" || t == "float64";
}

bool isPlySigned(const std::string& t) {
  return t == "char" || t == "int8" || t == "short" || t == "int16" || t == "int" || t == "int32";
}

// One header line (the "ply" and "end_header" lines aside) into `h`.
void readPlyHeaderLine(const std::string& path, int number, const std::string& line, PlyHeader& h) {
  const std::vector<std::string> w = words(line);
  const auto refuse = [&](const std::string& why) {
    throw InputError(path, "header line " + std::to_string(number),
                     "'" + line.substr(0, 60) + "': " + why);
  };
  if (w.empty()) refuse("a PLY header has no blank lines");
  if (w[0] == "comment" || w[0] == "obj_info") return;
  if (w[0] == "format") {
    if (!h.format.empty() || !h.elements.empty()) refuse("one format line, before the elements");
    if (w.size() != 3 ||
        (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian")) {
      refuse("expected 'format ascii|binary_little_endian|binary_big_endian VERSION'");
    }
    h.format = w[1];
  } else if (w[0] == "element") {
    if (h.format.empty()) refuse("the format line comes before the elements");
    PlyElement e;
    if (w.size() != 3 || !parseCount(w[2], &e.count)) {
      throw InputError(
          path, "header",
          "malformed element line '" + line.substr(0, 60) + "' (expected 'element NAME COUNT')");
    }
    e.name = w[1];
    // assimp reads a second element of a name into the arrays it sized for the first.
    for (const PlyElement& before : h.elements) {
      if (before.name == e.name) refuse("element '" + e.name + "' is declared twice");
    }
    h.elements.push_back(e);
  } else if (w[0] == "property") {
    if (h.elements.empty()) refuse("a property belongs to an element declared before it");
    PlyProperty p;
    if (w.size() == 3 && plyTypeSize(w[1]) > 0) {
      p.type = w[1];
      p.name = w[2];
    } else if (w.size() == 5 && w[1] == "list" && plyTypeSize(w[2]) > 0 && !isPlyFloat(w[2]) &&
               plyTypeSize(w[3]) > 0) {
      p.count_type = w[2];
      p.type = w[3];
      p.name = w[4];
    } else {
      refuse(
          "expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME' (TYPE: "
          "char, uchar, short, ushort, int, uint, float, double or int8 ... float64)");
    }
    for (const PlyProperty& before : h.elements.back().properties) {
      if (before.name == p.name) refuse("property '" + p.name + "' is declared twice");
    }
    h.elements.back().properties.push_back(p);
  } else {
    refuse("not a PLY header line (format, comment, obj_info, element, property, end_header)");
  }
}

// The header of a file that starts with "ply"; nothing for any other file.
std::optional<PlyHeader> readPlyHeader(const std::string& path) {
  const std::string head = readFilePrefix(path, kMaxMeshHeaderBytes);
  if (head.compare(0, 3, "ply") != 0) return std::nullopt;
  PlyHeader h;
  std::size_t line_start = 0;
  int number = 1;
  for (std::size_t i = 0; i < head.size(); ++i) {
    const auto c = static_cast<unsigned char>(head[i]);
    if (c == '\n' || c == '\r') {
      std::string line = head.substr(line_start, i - line_start);
      while (!line.empty() && (line.back() == ' ' || line.back() == '\t')) line.pop_back();
      if (c == '\r' && i + 1 < head.size() && head[i + 1] == '\n') ++i;  // CRLF: one line end
      if (number == 1) {
        // assimp takes the file for a PLY from its first three bytes alone.
        if (line != "ply") {
          throw InputError(path, "header line 1",
                           "'" + line.substr(0, 60) + "': a PLY's first line reads 'ply'");
        }
      } else if (line == "end_header") {
        if (h.format.empty()) throw InputError(path, "header", "no format line");
        h.body_offset = i + 1;
        return h;
      } else {
        readPlyHeaderLine(path, number, line, h);
      }
      line_start = i + 1;
      ++number;
    } else if (c < 0x20 && c != '\t') {
      throw InputError(
          path, "header line " + std::to_string(number),
          "holds the control character " + std::to_string(c) + "; a PLY header is text");
    }
  }
  // assimp reads on for ever looking for the header's end (the word inside a comment does not
  // count for it either).
  throw InputError(
      path, "header",
      "no 'end_header' within the first " + std::to_string(kMaxMeshHeaderBytes) + " bytes");
}

// A value of a binary body, as a double.
double plyBinaryValue(const unsigned char* p, const std::string& type, bool big_endian) {
  const int size = plyTypeSize(type);
  unsigned char b[8];
  for (int k = 0; k < size; ++k) b[k] = p[big_endian ? size - 1 - k : k];
  if (isPlyFloat(type)) {
    if (size == 4) {
      float f;
      std::memcpy(&f, b, 4);
      return f;
    }
    double d;
    std::memcpy(&d, b, 8);
    return d;
  }
  std::uint64_t u = 0;
  for (int k = size - 1; k >= 0; --k) u = (u << 8) | b[k];
  const double unsigned_value = static_cast<double>(u);
  // Two's complement: a set top bit counts -2^(bits - 1) instead of +2^(bits - 1).
  if (isPlySigned(type) && (u >> (8 * size - 1)) != 0) {
    return unsigned_value - std::ldexp(1.0, 8 * size);
  }
  return unsigned_value;
}

// A token of an ASCII body as the type wants it: an integer, or a decimal number (nan and inf
// included), in the forms assimp's own parsers read the same way.
bool plyAsciiValue(const std::string& token, const std::string& type, double* value) {
  std::size_t i = token[0] == '-' || token[0] == '+' ? 1 : 0;
  if (isPlyFloat(type)) {
    std::string rest = token.substr(i);
    std::transform(rest.begin(), rest.end(), rest.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (rest == "nan" || rest == "inf" || rest == "infinity") {
      *value = std::strtod(token.c_str(), nullptr);
      return true;
    }
    std::size_t digits = 0;
    while (i < token.size() && std::isdigit(static_cast<unsigned char>(token[i]))) ++i, ++digits;
    if (i < token.size() && token[i] == '.') {
      ++i;
      while (i < token.size() && std::isdigit(static_cast<unsigned char>(token[i]))) ++i, ++digits;
    }
    if (digits == 0) return false;
    if (i < token.size() && (token[i] == 'e' || token[i] == 'E')) {
      ++i;
      if (i < token.size() && (token[i] == '-' || token[i] == '+')) ++i;
      const std::size_t exponent = i;
      while (i < token.size() && std::isdigit(static_cast<unsigned char>(token[i]))) ++i;
      if (i == exponent) return false;
    }
    if (i != token.size()) return false;
    *value = std::strtod(token.c_str(), nullptr);
    return true;
  }
  const std::size_t first = i;
  while (i < token.size() && std::isdigit(static_cast<unsigned char>(token[i]))) ++i;
  if (i == first || i != token.size() || token.size() > 20) return false;
  *value = std::strtod(token.c_str(), nullptr);
  return true;
}

// The body of a PLY whose header is `h`, element by element.
void checkPlyBody(const std::string& path, const PlyHeader& h) {
  const std::string bytes = readFile(path, kMaxMeshFileBytes);
  std::uintmax_t vertices = 0;
  for (const PlyElement& e : h.elements) {
    if (e.name == "vertex") vertices = e.count;
  }
  const bool ascii = h.format == "ascii";
  const bool big_endian = h.format == "binary_big_endian";
  std::size_t at = h.body_offset;
  for (const PlyElement& e : h.elements) {
    if (e.properties.empty() && e.count > 0) {
      throw InputError(path, "element " + e.name,
                       "declares " + std::to_string(e.count) + " instances but no properties");
    }
    for (std::uintmax_t n = 0; n < e.count; ++n) {
      const std::string where = "element " + e.name + " " + std::to_string(n);
      const auto refuse = [&](const std::string& why) { throw InputError(path, where, why); };
      std::vector<std::string> tokens;
      std::size_t next = 0;
      if (ascii) {  // one instance a line
        if (at >= bytes.size()) refuse("missing: the file ends before it (truncated?)");
        std::size_t eol = bytes.find('\n', at);
        if (eol == std::string::npos) eol = bytes.size();
        tokens = words(bytes.substr(at, eol - at));
        at = eol + 1;
        if (tokens.empty()) refuse("is a blank line; an ASCII PLY has one element a line");
      }
      // The next value of the instance, checked against its type.
      const auto value = [&](const std::string& type, const std::string& name) {
        double v = 0;
        if (ascii) {
          if (next >= tokens.size()) refuse("has too few values (property " + name + ")");
          if (!plyAsciiValue(tokens[next], type, &v)) {
            refuse("'" + tokens[next].substr(0, 30) + "' is not a " + type + " (property " + name +
                   ")");
          }
          ++next;
          return v;
        }
        const std::size_t size = static_cast<std::size_t>(plyTypeSize(type));
        if (bytes.size() - at < size) refuse("missing: the file ends inside it (truncated?)");
        v = plyBinaryValue(reinterpret_cast<const unsigned char*>(bytes.data()) + at, type,
                           big_endian);
        at += size;
        return v;
      };
      for (const PlyProperty& p : e.properties) {
        if (p.count_type.empty()) {
          value(p.type, p.name);
          continue;
        }
        const double count = value(p.count_type, p.name);
        // Every item takes a value (ascii) or its size (binary) of what the file still holds.
        const double room = ascii ? static_cast<double>(tokens.size() - next)
                                  : static_cast<double>(bytes.size() - at) / plyTypeSize(p.type);
        if (!(count >= 0 && count <= room)) {
          refuse("property " + p.name + " lists " + std::to_string(count) +
                 " items, more than the " + (ascii ? "line" : "file") + " holds");
        }
        const bool indices =
            e.name == "face" && (p.name == "vertex_indices" || p.name == "vertex_index");
        for (std::size_t k = 0; k < static_cast<std::size_t>(count); ++k) {
          const double index = value(p.type, p.name);
          if (indices && !(index >= 0 && index < static_cast<double>(vertices) &&
                           index == std::floor(index))) {
            refuse("refers to vertex " + std::to_string(index) + ", the file has " +
                   std::to_string(vertices));
          }
        }
      }
      if (ascii && next != tokens.size()) {
        refuse("has " + std::to_string(tokens.size()) + " values, its properties " +
               std::to_string(next));
      }
    }
  }
}

// Every element takes at least a byte per property in every encoding, so a count the rest of
// the file cannot hold is refused from the header alone, before the body is read.
void checkPlyCounts(const std::string& path, std::uintmax_t size, const PlyHeader& h) {
  const std::uintmax_t body = size - std::min<std::uintmax_t>(size, h.body_offset);
  for (const PlyElement& e : h.elements) {
    if (e.name == "face" && e.count > kMaxMeshTriangles) {
      throw InputError(path, "element face", tooManyTriangles(e.count));
    }
    const std::uintmax_t properties = e.properties.size();
    if (e.count > body / std::max<std::uintmax_t>(1, properties)) {
      throw InputError(path, "element " + e.name,
                       "the header declares " + std::to_string(e.count) + " elements of " +
                           std::to_string(properties) + " properties, but only " +
                           std::to_string(body) + " bytes follow it (truncated or lying header)");
    }
  }
}

// A file named .ply must be one; a file of another extension is checked when it starts like one.
// The header of a PLY, checked with its body; nothing for another file.
std::optional<PlyHeader> checkPlyFile(const std::string& path, std::uintmax_t size,
                                      bool named_ply) {
  std::optional<PlyHeader> header = readPlyHeader(path);
  if (!header) {
    if (named_ply) throw InputError(path, "header", "does not start with 'ply'");
    return std::nullopt;
  }
  checkPlyCounts(path, size, *header);
  checkPlyBody(path, *header);
  return header;
}

// assimp 5.2 skips one '\n' right after the line that ends a binary PLY's header, so a body
// whose first byte is 0x0A (x = -0.01f is 0A D7 23 BC) is read a byte off: garbage
// coordinates, a failed assertion that aborts the process, or a crash. For such a file (its
// header `h`, as checkPlyFile read it) this returns its bytes with that line ended by "\r\n"
// instead (assimp then skips the '\n' of the pair and reads the body whole); nothing otherwise.
std::optional<std::string> binaryPlyWithSafeHeaderEnd(const std::string& path, const PlyHeader& h) {
  if (h.format == "ascii") return std::nullopt;
  const std::size_t eol = h.body_offset - 1;  // the header's last line end
  const std::string head = readFilePrefix(path, h.body_offset + 1);
  if (head.size() <= h.body_offset || head[eol] != '\n' || head[h.body_offset] != '\n' ||
      (eol > 0 && head[eol - 1] == '\r')) {
    return std::nullopt;
  }
  std::string out = readFile(path, kMaxMeshFileBytes);
  out.insert(eol, 1, '\r');
  return out;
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
      throw InputError(path, field,
                       "the importer returned a mesh without its vertex or face array");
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

// The checks of a mesh file before assimp reads it; the header of a PLY, which it returns.
std::optional<PlyHeader> checkMeshFile(const std::string& path, std::uintmax_t size) {
  if (size > kMaxMeshFileBytes) {
    throw InputError(path, "",
                     "is " + std::to_string(size) + " bytes, more than the limit of " +
                         std::to_string(kMaxMeshFileBytes) + " for a mesh file");
  }
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".stl") checkStlHeader(path, size);
  if (ext == ".off") checkOffHeader(path, size);
  if (ext == ".dae") checkColladaInstances(path);
  // assimp reads a file by its extension's importer, and picks one by the content only for
  // other extensions, so a file that starts like a PLY is read as one unless another
  // importer claims its extension (a binary STL's free header may start with "ply").
  if (ext != ".stl" && ext != ".obj" && ext != ".off" && ext != ".dae") {
    return checkPlyFile(path, size, ext == ".ply");
  }
  return std::nullopt;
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
  const std::optional<PlyHeader> ply_header = checkMeshFile(path, size);

  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  // No aiProcess_JoinIdenticalVertices: fromTriangles welds with a tolerance anyway, and the
  // assimp pass would cost more than the whole face extraction.
  // Read without post-processing, checked (checkImportedMeshes), then triangulated: assimp's
  // triangulation trusts the faces it is given.
  const std::optional<std::string> ply =
      ply_header ? binaryPlyWithSafeHeaderEnd(path, *ply_header) : std::nullopt;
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
