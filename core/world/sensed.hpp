#pragma once
// What the range finder saw that no model explains: the unmodelled clutter of the V-area as
// the planner knows it, an occupancy model of axis-aligned boxes standing on the table. It is
// part of the world's state (Scene::sensed): every collision world built from a scene that
// carries it treats the boxes as obstacles, and a plan records it per task step so that
// validation checks the same moves against the same boxes.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace handey {

/// The name collision reports give the sensed boxes ("link4 / sensed").
inline constexpr const char* kSensedBodyName = "sensed";

struct SensedOccupancy {
  /// Occupied space, world frame, each box {min, max}; already grown by `padding`.
  std::vector<Eigen::Matrix<double, 6, 1>> boxes;
  double cell = 0.0;     ///< size of the grid cells the columns were built on (m)
  double padding = 0.0;  ///< how far each box was grown beyond what was seen (m)
  /// Where the map came from ("simulated range finder, seed 3", "depth.png") and the policy
  /// the model was built by, in words; both are written to the plan.
  std::string source;
  std::string policy;
  /// Why there is no model, or what it could not cover ("the V-area is empty: nothing is
  /// treated as occupied"); empty when the model was built in full.
  std::string note;
  int clutter_pixels = 0;  ///< returns no modelled body explains
  int unseen_columns = 0;  ///< cells of the V-area the sensor never saw, taken as occupied

  bool empty() const { return boxes.empty(); }
  static Eigen::Matrix<double, 6, 1> box(const Eigen::Vector3d& min, const Eigen::Vector3d& max) {
    Eigen::Matrix<double, 6, 1> b;
    b << min, max;
    return b;
  }
};

}  // namespace handey
