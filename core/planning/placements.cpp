#include "core/planning/placements.hpp"

#include <algorithm>

namespace handey {

Eigen::Vector3d regraspSpot(const AxisBox& area) {
  return {area.center().x(), area.center().y(), area.min.z()};
}

std::vector<char> fittingPhis(const Placement& placement, const std::vector<Eigen::Vector3d>& hull,
                              const AxisBox& area, const Eigen::Vector3d& spot, int samples,
                              double lift, double* height) {
  std::vector<char> fits(static_cast<size_t>(std::max(samples, 0)), 0);
  const Eigen::Vector3d lifted = spot + Eigen::Vector3d(0.0, 0.0, lift);
  double highest = 0.0;
  for (int k = 0; k < samples; ++k) {
    const Pose pose = placementPose(placement, k * 2.0 * 3.14159265358979323846 / samples, lifted);
    bool inside = true;
    for (const Eigen::Vector3d& v : hull) {
      const Eigen::Vector3d w = pose * v;
      highest = std::max(highest, w.z() - spot.z());
      inside = inside && area.contains(w);
    }
    fits[static_cast<size_t>(k)] = inside ? 1 : 0;
  }
  if (height != nullptr) *height = highest;
  return fits;
}

}  // namespace handey
