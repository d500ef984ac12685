#include "core/geometry/placements.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/common/error.hpp"

namespace handey {
namespace {

std::string formatPoint(const Eigen::Vector3d& p) {
  std::ostringstream out;
  out.precision(6);
  out << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return out.str();
}

// Signed distance of p (in the polygon's plane) from the boundary of a convex polygon that
// runs counter-clockwise about `normal`: positive inside.
double insideDistance(const Loop& polygon, const Eigen::Vector3d& normal,
                      const Eigen::Vector3d& p) {
  double nearest = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < polygon.size(); ++k) {
    const Eigen::Vector3d& a = polygon[k];
    const Eigen::Vector3d& b = polygon[(k + 1) % polygon.size()];
    const Eigen::Vector3d along = b - a;
    if (along.norm() == 0.0) continue;
    const Eigen::Vector3d inward = normal.cross(along).normalized();
    nearest = std::min(nearest, inward.dot(p - a));
  }
  return nearest;
}

}  // namespace

Pose Placement::onTable(double phi) const {
  const Eigen::Quaterniond down =
      Eigen::Quaterniond::FromTwoVectors(normal, -Eigen::Vector3d::UnitZ());
  Pose pose = Pose::Identity();
  pose.linear() =
      Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitZ()).toRotationMatrix() * down.toRotationMatrix();
  pose.translation() = -(pose.linear() * com_foot);
  return pose;
}

std::vector<Placement> computePlacements(const Polyhedron& part, const std::string& source) {
  const std::string& name = source.empty() ? part.source() : source;
  if (!part.isClosed()) {
    throw InputError(name, "mesh", "the part's mesh is not closed: it has no centre of mass");
  }
  if (!(part.volume() > 0.0)) {
    throw InputError(name, "mesh", "the part's mesh encloses no volume");
  }
  const Polyhedron hull = part.convexHull();
  const Eigen::Vector3d com = part.centerOfMass();
  const double diagonal = part.bounds().diagonal().norm();
  const double tolerance = 1e-9 * (1.0 + diagonal);
  for (const Face& face : hull.faces()) {
    if (face.normal.dot(com) - face.offset > -tolerance) {
      throw InputError(name, "mesh",
                       "the centre of mass " + formatPoint(com) +
                           " does not lie inside the part's convex hull: the mesh is "
                           "inconsistent (inverted or overlapping shells?)");
    }
  }

  // Faces of the part in a hull face's plane touch the table when the part rests on it.
  const double plane_tolerance = 1e-6 * (1.0 + diagonal);
  std::vector<Placement> all;
  for (const Face& face : hull.faces()) {
    if (face.outline.empty() || face.outline.front().size() < 3) continue;
    Placement p;
    p.hull_face = face.index;
    p.normal = face.normal;
    p.offset = face.offset;
    p.outline = face.outline.front();
    p.area = face.area;
    const double height = face.offset - face.normal.dot(com);
    p.com_height = height;
    p.com_foot = com + height * face.normal;
    p.margin = insideDistance(p.outline, p.normal, p.com_foot);
    p.stable = p.margin > tolerance;
    for (const Face& f : part.faces()) {
      if (f.normal.dot(face.normal) > std::cos(kCoplanarAngle * 10.0) &&
          std::abs(f.offset - face.offset) < plane_tolerance) {
        p.touching_faces.push_back(f.index);
      }
    }
    all.push_back(std::move(p));
  }
  std::stable_sort(all.begin(), all.end(), [](const Placement& a, const Placement& b) {
    if (a.stable != b.stable) return a.stable;
    return a.margin > b.margin;
  });
  for (size_t k = 0; k < all.size(); ++k) all[k].index = static_cast<int>(k);
  return all;
}

std::vector<Placement> stablePlacements(const Polyhedron& part, const std::string& source) {
  std::vector<Placement> all = computePlacements(part, source);
  all.erase(std::remove_if(all.begin(), all.end(), [](const Placement& p) { return !p.stable; }),
            all.end());
  return all;
}

Pose placementPose(const Placement& placement, double phi, const Eigen::Vector3d& spot) {
  Pose pose = placement.onTable(phi);
  pose.translation() += spot;
  return pose;
}

Eigen::Matrix3d downRotation(const Placement& placement) {
  return Eigen::Quaterniond::FromTwoVectors(placement.normal, -Eigen::Vector3d::UnitZ())
      .toRotationMatrix();
}

double restingLift(const Polyhedron& part, const Eigen::Matrix3d& rotation) {
  double z_min = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& v : part.vertices()) z_min = std::min(z_min, (rotation * v).z());
  return -z_min;
}

std::vector<Placement> placementsByHullFace(const Polyhedron& part, double min_margin) {
  std::vector<Placement> all = computePlacements(part);
  all.erase(std::remove_if(all.begin(), all.end(),
                           [&](const Placement& p) { return !p.stable || p.margin < min_margin; }),
            all.end());
  std::sort(all.begin(), all.end(),
            [](const Placement& a, const Placement& b) { return a.hull_face < b.hull_face; });
  return all;
}

}  // namespace handey
