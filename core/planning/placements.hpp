#pragma once
// Where the regrasp planner puts a part down (paper section 4.7): the spot in the regrasp
// area and the turns about the vertical at which the part, resting on one of its stable
// placements (core/geometry/placements.hpp), stays inside the area.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/geometry/placements.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// Where parts are put down in an area: the centre of its floor.
Eigen::Vector3d regraspSpot(const AxisBox& area);

/// For each of `samples` turns phi = k 2 pi / samples, whether the part (given by the vertices
/// of its hull, part frame) resting on `placement` at `spot` + lift stays inside `area`; the
/// highest point reached over the table (m) goes to *height when given.
std::vector<char> fittingPhis(const Placement& placement, const std::vector<Eigen::Vector3d>& hull,
                              const AxisBox& area, const Eigen::Vector3d& spot, int samples,
                              double lift, double* height = nullptr);

}  // namespace handey
