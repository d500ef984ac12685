#pragma once
// Point-in-polygon for a planar region with holes, in the coordinates of its plane.

#include <Eigen/Core>
#include <vector>

namespace handey {

/// One closed loop of a planar outline (the last point is not repeated), either orientation.
using Loop2 = std::vector<Eigen::Vector2d>;

/// Whether a point on the boundary (an edge or a vertex of any loop) counts as inside.
enum class PolygonBoundary { Outside, Inside };

/// p lies in the region whose outer boundary is loops[0] and whose holes are loops[1..]
/// (holes inside the outer loop and apart from each other, as a face outline has them). A point
/// on the boundary counts as `boundary` says; "on" is decided with Boost.Geometry's side test,
/// which treats a point within rounding of an edge as on it.
bool pointInPolygon(const std::vector<Loop2>& loops, const Eigen::Vector2d& p,
                    PolygonBoundary boundary = PolygonBoundary::Outside);

}  // namespace handey
