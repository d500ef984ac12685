// Polyhedron::loadMesh: mesh files through assimp.

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {
namespace {

void collectNode(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
                 const Eigen::Vector3d& scale, std::vector<Eigen::Vector3d>& vertices,
                 std::vector<Eigen::Vector3i>& triangles) {
  const aiMatrix4x4 transform = parent * node.mTransformation;
  // A mirroring node transform turns the winding inside out; undo that per node.
  const bool mirrored = transform.Determinant() * scale.prod() < 0.0;
  for (unsigned m = 0; m < node.mNumMeshes; ++m) {
    const aiMesh* mesh = scene.mMeshes[node.mMeshes[m]];
    if (mesh == nullptr) continue;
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
      collectNode(scene, *node.mChildren[c], transform, scale, vertices, triangles);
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
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path, "", "cannot read mesh file: " + ec.message());
  if (size == 0) throw InputError(path, "", "mesh file is empty (0 bytes)");

  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  // No aiProcess_JoinIdenticalVertices: fromTriangles welds with a tolerance anyway, and the
  // assimp pass would cost more than the whole face extraction.
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_SortByPType);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    const std::string reason = importer.GetErrorString();
    throw InputError(
        path, "", "cannot read mesh: " + (reason.empty() ? std::string("unknown error") : reason));
  }
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  collectNode(*scene, *scene->mRootNode, aiMatrix4x4(), scale, vertices, triangles);
  if (triangles.empty()) throw InputError(path, "", "mesh file contains no triangles");
  Polyhedron poly = fromTriangles(vertices, triangles, path);
  if (poly.triangles().empty()) {
    throw InputError(path, "", "mesh file contains only degenerate triangles");
  }
  return poly;
}

}  // namespace handey
