#pragma once
// Small VTK helpers shared by the scene renderer's files: a pose as a VTK matrix, line
// segments as poly data and an unlit, unpickable line actor.

#include <vtkActor.h>
#include <vtkMatrix4x4.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>

#include <Eigen/Core>
#include <vector>

#include "core/common/pose.hpp"

namespace handey {

vtkSmartPointer<vtkMatrix4x4> toVtk(const Pose& pose);
/// Line segments: points 2k and 2k+1 are the ends of segment k.
vtkSmartPointer<vtkPolyData> linesPolyData(const std::vector<Eigen::Vector3d>& ends);
vtkSmartPointer<vtkActor> lineActor(vtkPolyData* data, const Eigen::Vector3d& color, double width);

}  // namespace handey
