#pragma once
// Conversion of core polyhedra to VTK poly data: shaded surfaces with flat per-face normals
// (each planar face keeps its own points so it shades flat), and the crease edges as lines.

#include <vtkPolyData.h>
#include <vtkSmartPointer.h>

#include "core/geometry/polyhedron.hpp"

namespace handey {

/// Name of the int cell array holding, for every triangle, the index of its planar face in
/// Polyhedron::faces() (-1 when the polyhedron has no face grouping). Picking reads it.
inline constexpr const char* kFaceIndexArray = "handey_face";

/// Triangles with per-face point normals and the kFaceIndexArray cell array. Points are
/// shared inside a planar face and duplicated between faces, so planar faces shade flat.
/// With `hatch_spacing` > 0, texture coordinates in metres / spacing along two axes of each
/// face plane are added (for a stripe texture that marks clutter).
vtkSmartPointer<vtkPolyData> toPolyData(const Polyhedron& polyhedron, double hatch_spacing = 0);

/// The edges between faces whose dihedral angle departs from flat by more than
/// `min_crease` (radians), as line cells: the outline a CAD view draws over the shading.
vtkSmartPointer<vtkPolyData> creaseEdges(const Polyhedron& polyhedron, double min_crease = 0.35);

}  // namespace handey
