#pragma once
// Limits against hostile mesh files, checked by Polyhedron::loadMesh so that no file can make
// the importer allocate without bound (README, "Reliability").

#include <cstddef>
#include <cstdint>

namespace handey {

/// A mesh file larger than this is refused before assimp opens it. A binary STL of
/// kMaxMeshTriangles triangles takes 38 MB.
inline constexpr std::uintmax_t kMaxMeshFileBytes = std::uintmax_t{512} << 20;

/// A mesh with more triangles than this is refused. Binary STL, PLY and OFF headers declare
/// their counts, which are checked (against this and against the bytes the file holds) before
/// assimp allocates for them; any other format is checked once assimp has read it. Real parts
/// have thousands (featuretype.STL: 3,476); a robot link a few hundred thousand at most. At the
/// limit, with the bodies' limit below, `plan` stays under 2 GB and 60 s (measured: a 750,000-
/// triangle obstacle beside Figure 1's cell, every triangle its own face, 13 s and 1.7 GB).
inline constexpr std::size_t kMaxMeshTriangles = 750'000;

/// The meshes of a scene's bodies (each body counted, a mesh shared by several once for each)
/// hold at most this many triangles together; so do the meshes of its robot's links.
inline constexpr std::size_t kMaxSceneTriangles = 750'000;

/// A COLLADA file may hold at most this many <instance_node> elements: assimp copies the
/// instanced node tree for every one, so a chain of them nested in each other grows the node
/// tree exponentially from a small file (a "billion laughs"). Robot and part meshes use none.
inline constexpr std::size_t kMaxColladaNodeInstances = 16;

/// The header of a PLY or OFF file must end within this many bytes.
inline constexpr std::size_t kMaxMeshHeaderBytes = std::size_t{64} << 10;

}  // namespace handey
