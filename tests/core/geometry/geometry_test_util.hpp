#pragma once
// Small helpers of the geometry tests: a unit cube as raw triangles, writing meshes to
// temporary files, and outline checks.

#include <Eigen/Core>
#include <array>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "core/geometry/polyhedron.hpp"

namespace handey::test {

/// The corners of [0, 1]^3, vertex i at ((i & 1), (i & 2) / 2, (i & 4) / 4).
inline std::vector<Eigen::Vector3d> unitCubeVertices() {
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < 8; ++i) v.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  return v;
}

/// Twelve outward (counter-clockwise seen from outside) triangles of unitCubeVertices().
inline std::vector<Eigen::Vector3i> unitCubeTriangles() {
  return {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
          {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
}

/// The surface of a union of unit voxels (filled(i, j, k) for i, j, k in [0, n)): two
/// outward triangles per exposed voxel side, lattice points shared, so a solid without
/// edge-touching voxels gives a closed manifold mesh with many collinear vertices.
template <typename Filled>
Polyhedron voxelSolid(int n, Filled filled, const std::string& source = "voxels") {
  std::map<std::array<int, 3>, int> index;
  std::vector<Eigen::Vector3d> vertices;
  auto vertex = [&](std::array<int, 3> p) {
    auto it = index.find(p);
    if (it != index.end()) return it->second;
    vertices.emplace_back(p[0], p[1], p[2]);
    index.emplace(p, static_cast<int>(vertices.size()) - 1);
    return static_cast<int>(vertices.size()) - 1;
  };
  auto inside = [&](int i, int j, int k) {
    return i >= 0 && j >= 0 && k >= 0 && i < n && j < n && k < n && filled(i, j, k);
  };
  std::vector<Eigen::Vector3i> triangles;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      for (int k = 0; k < n; ++k) {
        if (!filled(i, j, k)) continue;
        for (int axis = 0; axis < 3; ++axis) {
          for (int sign : {-1, 1}) {
            std::array<int, 3> cell = {i, j, k};
            std::array<int, 3> next = cell;
            next[axis] += sign;
            if (inside(next[0], next[1], next[2])) continue;
            const int b = (axis + 1) % 3, c = (axis + 2) % 3;
            std::array<int, 4> quad;
            const int corners[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};  // CCW about +axis
            for (int q = 0; q < 4; ++q) {
              std::array<int, 3> p = cell;
              if (sign > 0) p[axis] += 1;
              p[b] += corners[q][0];
              p[c] += corners[q][1];
              quad[q] = vertex(p);
            }
            if (sign < 0) std::swap(quad[1], quad[3]);
            triangles.emplace_back(quad[0], quad[1], quad[2]);
            triangles.emplace_back(quad[0], quad[2], quad[3]);
          }
        }
      }
    }
  }
  return Polyhedron::fromTriangles(vertices, triangles, source);
}

/// Writes an ASCII STL file of the triangles and returns its path.
inline std::string writeAsciiStl(const std::string& path, const std::vector<Eigen::Vector3d>& v,
                                 const std::vector<Eigen::Vector3i>& t) {
  std::ofstream out(path);
  out << "solid test\n";
  for (const Eigen::Vector3i& tri : t) {
    out << " facet normal 0 0 0\n  outer loop\n";
    for (int k = 0; k < 3; ++k) {
      out << "   vertex " << v[tri[k]].x() << " " << v[tri[k]].y() << " " << v[tri[k]].z() << "\n";
    }
    out << "  endloop\n endfacet\n";
  }
  out << "endsolid test\n";
  return path;
}

inline std::string writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  return path;
}

/// Twice the signed area of a loop about `normal` (positive when counter-clockwise).
inline double loopSignedArea(const Loop& loop, const Eigen::Vector3d& normal) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < loop.size(); ++i) sum += loop[i].cross(loop[(i + 1) % loop.size()]);
  return 0.5 * sum.dot(normal);
}

}  // namespace handey::test
