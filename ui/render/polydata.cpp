#include "ui/render/polydata.hpp"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkFloatArray.h>
#include <vtkIntArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace handey {
namespace {

Eigen::Vector3d triangleNormal(const Polyhedron& poly, int t) {
  const auto& tri = poly.triangles()[t];
  const auto& v = poly.vertices();
  const Eigen::Vector3d n = (v[tri[1]] - v[tri[0]]).cross(v[tri[2]] - v[tri[0]]);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::UnitZ();
}

// Two unit axes spanning the plane with normal n.
void planeAxes(const Eigen::Vector3d& n, Eigen::Vector3d* u, Eigen::Vector3d* v) {
  const Eigen::Vector3d helper =
      std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  *u = helper.cross(n).normalized();
  *v = n.cross(*u);
}

}  // namespace

vtkSmartPointer<vtkPolyData> toPolyData(const Polyhedron& polyhedron, double hatch_spacing) {
  const auto& vertices = polyhedron.vertices();
  const auto& triangles = polyhedron.triangles();
  const auto& faces = polyhedron.faces();
  const auto& triangle_face = polyhedron.triangleFace();
  const bool grouped = triangle_face.size() == triangles.size() && !faces.empty();

  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToDouble();
  auto normals = vtkSmartPointer<vtkFloatArray>::New();
  normals->SetName("Normals");
  normals->SetNumberOfComponents(3);
  auto tcoords = vtkSmartPointer<vtkFloatArray>::New();
  tcoords->SetName("TCoords");
  tcoords->SetNumberOfComponents(2);
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  auto face_ids = vtkSmartPointer<vtkIntArray>::New();
  face_ids->SetName(kFaceIndexArray);
  face_ids->SetNumberOfComponents(1);

  // A point per (face, vertex): shared inside a face, duplicated across faces. Cells keep
  // the triangle order, so a picked cell id is a triangle index of the polyhedron.
  std::unordered_map<long long, vtkIdType> point_of;
  const long long n_vertices = static_cast<long long>(vertices.size());
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const int face = grouped ? triangle_face[t] : -1;
    const bool face_ok = face >= 0 && face < static_cast<int>(faces.size());
    const Eigen::Vector3d normal =
        face_ok ? faces[face].normal : triangleNormal(polyhedron, static_cast<int>(t));
    // Ungrouped triangles get their own points (key by triangle) so they shade flat too.
    const long long group = face_ok ? face : -1 - static_cast<long long>(t);
    Eigen::Vector3d u = Eigen::Vector3d::UnitX(), v = Eigen::Vector3d::UnitY();
    if (hatch_spacing > 0) planeAxes(normal, &u, &v);
    vtkIdType ids[3];
    for (int k = 0; k < 3; ++k) {
      const int vi = triangles[t][k];
      const long long key = group * n_vertices + vi;
      auto found = point_of.find(key);
      if (found != point_of.end()) {
        ids[k] = found->second;
        continue;
      }
      const Eigen::Vector3d& p = vertices[vi];
      ids[k] = points->InsertNextPoint(p.x(), p.y(), p.z());
      normals->InsertNextTuple3(normal.x(), normal.y(), normal.z());
      if (hatch_spacing > 0) {
        tcoords->InsertNextTuple2(p.dot(u) / hatch_spacing, p.dot(v) / hatch_spacing);
      }
      point_of.emplace(key, ids[k]);
    }
    cells->InsertNextCell(3, ids);
    face_ids->InsertNextValue(face_ok ? face : -1);
  }

  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->SetPolys(cells);
  data->GetPointData()->SetNormals(normals);
  if (hatch_spacing > 0) data->GetPointData()->SetTCoords(tcoords);
  data->GetCellData()->AddArray(face_ids);
  return data;
}

vtkSmartPointer<vtkPolyData> creaseEdges(const Polyhedron& polyhedron, double min_crease) {
  const auto& vertices = polyhedron.vertices();
  const auto& triangles = polyhedron.triangles();
  // Undirected mesh edge -> the triangles on it.
  std::unordered_map<long long, std::vector<int>> sides;
  const long long n = static_cast<long long>(vertices.size());
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const long long a = triangles[t][k];
      const long long b = triangles[t][(k + 1) % 3];
      sides[std::min(a, b) * n + std::max(a, b)].push_back(static_cast<int>(t));
    }
  }
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToDouble();
  for (const auto& p : vertices) points->InsertNextPoint(p.x(), p.y(), p.z());
  auto lines = vtkSmartPointer<vtkCellArray>::New();
  const double cos_limit = std::cos(min_crease);
  for (const auto& [key, tris] : sides) {
    bool crease = tris.size() != 2;  // open or non-manifold edges are always drawn
    if (!crease) {
      const double c = triangleNormal(polyhedron, tris[0]).dot(triangleNormal(polyhedron, tris[1]));
      crease = c < cos_limit;
    }
    if (!crease) continue;
    const vtkIdType ids[2] = {static_cast<vtkIdType>(key / n), static_cast<vtkIdType>(key % n)};
    lines->InsertNextCell(2, ids);
  }
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->SetLines(lines);
  return data;
}

}  // namespace handey
