// Polyhedron -> vtkPolyData: every triangle kept in order, flat per-face normals, the face
// index of each triangle for picking, and the crease edges only.

#include "ui/render/polydata.hpp"

#include <gtest/gtest.h>
#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkPointData.h>

#include <set>

namespace handey {
namespace {

TEST(PolyDataTest, BoxHasFlatFacesWithTheirNormalsAndFaceIndices) {
  const Polyhedron box = Polyhedron::box(Eigen::Vector3d(0.2, 0.1, 0.05));
  ASSERT_EQ(box.faces().size(), 6u);
  auto data = toPolyData(box);
  EXPECT_EQ(data->GetNumberOfCells(), static_cast<vtkIdType>(box.triangles().size()));
  // Points are shared inside a face and split between faces: 4 corners x 6 faces.
  EXPECT_EQ(data->GetNumberOfPoints(), 24);
  vtkDataArray* normals = data->GetPointData()->GetNormals();
  vtkDataArray* faces = data->GetCellData()->GetArray(kFaceIndexArray);
  ASSERT_NE(normals, nullptr);
  ASSERT_NE(faces, nullptr);
  std::set<int> seen;
  for (vtkIdType c = 0; c < data->GetNumberOfCells(); ++c) {
    const int face = static_cast<int>(faces->GetTuple1(c));
    EXPECT_EQ(face, box.triangleFace()[c]);
    seen.insert(face);
    const Eigen::Vector3d expected = box.faces()[face].normal;
    vtkIdType n_ids = 0;
    const vtkIdType* ids = nullptr;
    data->GetCellPoints(c, n_ids, ids);
    ASSERT_EQ(n_ids, 3);
    for (int k = 0; k < 3; ++k) {
      double n[3];
      normals->GetTuple(ids[k], n);
      EXPECT_NEAR((Eigen::Vector3d(n[0], n[1], n[2]) - expected).norm(), 0.0, 1e-6);
    }
  }
  EXPECT_EQ(seen.size(), 6u);
}

TEST(PolyDataTest, CreaseEdgesOfABoxAreItsTwelveEdgesNotTheFaceDiagonals) {
  const Polyhedron box = Polyhedron::box(Eigen::Vector3d(1, 1, 1));
  auto edges = creaseEdges(box);
  EXPECT_EQ(edges->GetNumberOfLines(), 12);
  // A fine cylinder's side seams are smooth: only the two rims (and no seams) are drawn.
  const Polyhedron cylinder = Polyhedron::cylinder(0.1, 0.3, 48);
  const vtkIdType rims = creaseEdges(cylinder)->GetNumberOfLines();
  EXPECT_EQ(rims, 2 * 48);
}

TEST(PolyDataTest, HatchedSurfacesCarryTextureCoordinates) {
  auto plain = toPolyData(Polyhedron::box(Eigen::Vector3d(1, 1, 1)));
  auto hatched = toPolyData(Polyhedron::box(Eigen::Vector3d(1, 1, 1)), 0.01);
  EXPECT_EQ(plain->GetPointData()->GetTCoords(), nullptr);
  ASSERT_NE(hatched->GetPointData()->GetTCoords(), nullptr);
  EXPECT_EQ(hatched->GetPointData()->GetTCoords()->GetNumberOfTuples(),
            hatched->GetNumberOfPoints());
}

}  // namespace
}  // namespace handey
