#include "core/robot/gripper.hpp"

#include <cmath>

#include "core/common/error.hpp"
#include "core/common/format.hpp"

namespace handey {
namespace {

constexpr double kOpeningTolerance = 1e-9;  // metres

void requireSize(const Eigen::Vector3d& size, const std::string& field) {
  for (int i = 0; i < 3; ++i) {
    HANDEY_THROW_UNLESS(std::isfinite(size[i]) && size[i] > 0.0, "",
                        field + "[" + std::to_string(i) + "]",
                        "box size must be positive and finite, got " + shortNumber(size[i], 17));
  }
}

}  // namespace

const std::array<const char*, 4> Gripper::kBoxNames = {
    "gripper/force_sensor", "gripper/cross_piece", "gripper/finger_left", "gripper/finger_right"};

Gripper::Gripper(const GripperSpec& spec) : spec_(spec) {
  HANDEY_THROW_UNLESS(isFinite(spec.mount_pose), "", "gripper.mount_pose", "pose must be finite");
  requireSize(spec.force_sensor, "gripper.force_sensor");
  requireSize(spec.cross_piece, "gripper.cross_piece");
  requireSize(spec.finger, "gripper.finger");
  HANDEY_THROW_UNLESS(std::isfinite(spec.opening_min) && std::isfinite(spec.opening_max) &&
                          spec.opening_min >= 0.0 && spec.opening_min <= spec.opening_max,
                      "", "gripper.opening",
                      "need 0 <= min <= max, got [" + shortNumber(spec.opening_min, 17) + ", " +
                          shortNumber(spec.opening_max, 17) + "]");
  HANDEY_THROW_UNLESS(std::isfinite(spec.grip_depth) && spec.grip_depth >= 0.0 &&
                          spec.grip_depth <= spec.finger.z(),
                      "", "gripper.grip_depth",
                      "must lie in [0, finger length " + shortNumber(spec.finger.z(), 17) +
                          "], got " + shortNumber(spec.grip_depth, 17));
  sizes_ = {spec.force_sensor, spec.cross_piece, spec.finger, spec.finger};
}

double Gripper::clampOpening(double opening) const {
  HANDEY_THROW_UNLESS(!std::isnan(opening), "", "opening", "gripper opening is NaN");
  if (opening < 0.0) return spec_.opening_max;
  return std::min(std::max(opening, spec_.opening_min), spec_.opening_max);
}

double Gripper::validatedOpening(double opening, const std::string& field) const {
  HANDEY_THROW_UNLESS(std::isfinite(opening), "", field,
                      "gripper opening must be finite, got " + shortNumber(opening, 17));
  if (opening < 0.0) return spec_.opening_max;
  HANDEY_THROW_UNLESS(opening >= spec_.opening_min - kOpeningTolerance &&
                          opening <= spec_.opening_max + kOpeningTolerance,
                      "", field,
                      "gripper opening " + shortNumber(opening, 17) + " outside the range [" +
                          shortNumber(spec_.opening_min, 17) + ", " +
                          shortNumber(spec_.opening_max, 17) + "]");
  return clampOpening(opening);
}

double Gripper::length() const {
  return spec_.force_sensor.z() + spec_.cross_piece.z() + spec_.finger.z();
}

Pose Gripper::boxPose(int index, double opening) const {
  const double fs = spec_.force_sensor.z();
  const double cp = spec_.cross_piece.z();
  const double f = spec_.finger.z();
  Pose pose = Pose::Identity();
  switch (index) {
    case kForceSensor:
      pose.translation() = Eigen::Vector3d(0, 0, 0.5 * fs);
      break;
    case kCrossPiece:
      pose.translation() = Eigen::Vector3d(0, 0, fs + 0.5 * cp);
      break;
    case kFingerLeft:
    case kFingerRight: {
      const double side = index == kFingerLeft ? 1.0 : -1.0;
      const double y = 0.5 * clampOpening(opening) + 0.5 * spec_.finger.y();
      pose.translation() = Eigen::Vector3d(0, side * y, fs + cp + 0.5 * f);
      break;
    }
    default:
      throw InputError("", "gripper box", "unknown box index " + std::to_string(index));
  }
  return pose;
}

std::array<GripperBox, 4> Gripper::boxes(double opening) const {
  std::array<GripperBox, 4> out;
  for (int i = 0; i < 4; ++i) {
    out[static_cast<size_t>(i)] = {kBoxNames[static_cast<size_t>(i)], boxSize(i),
                                   boxPose(i, opening)};
  }
  return out;
}

Pose Gripper::gripPoint() const {
  Pose pose = Pose::Identity();
  pose.translation() = Eigen::Vector3d(0, 0, length() - spec_.grip_depth);
  return pose;
}

}  // namespace handey
