#include "core/perception/second_look.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>

#include "core/common/error.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Turn {
  Eigen::Vector3d axis;
  double angle;
  const char* name;
};

// About horizontal axes of the world only (x, y and the diagonals): a turn about the vertical
// shows the sensor the same side again.
const Turn kTurns[] = {
    {Eigen::Vector3d::UnitX(), kPi / 2, "quarter turn about world +x"},
    {Eigen::Vector3d::UnitX(), -kPi / 2, "quarter turn about world -x"},
    {Eigen::Vector3d::UnitY(), kPi / 2, "quarter turn about world +y"},
    {Eigen::Vector3d::UnitY(), -kPi / 2, "quarter turn about world -y"},
    {Eigen::Vector3d::UnitX(), kPi, "half turn about world x"},
    {Eigen::Vector3d::UnitY(), kPi, "half turn about world y"},
    {Eigen::Vector3d::UnitX(), kPi / 4, "45-degree tilt about world +x"},
    {Eigen::Vector3d::UnitX(), -kPi / 4, "45-degree tilt about world -x"},
    {Eigen::Vector3d::UnitY(), kPi / 4, "45-degree tilt about world +y"},
    {Eigen::Vector3d::UnitY(), -kPi / 4, "45-degree tilt about world -y"},
    {Eigen::Vector3d(1, 1, 0).normalized(), kPi / 2, "quarter turn about world +x+y"},
    {Eigen::Vector3d(1, 1, 0).normalized(), -kPi / 2, "quarter turn about world -x-y"},
    {Eigen::Vector3d(-1, 1, 0).normalized(), kPi / 2, "quarter turn about world -x+y"},
    {Eigen::Vector3d(-1, 1, 0).normalized(), -kPi / 2, "quarter turn about world +x-y"},
    {Eigen::Vector3d(1, 1, 0).normalized(), kPi, "half turn about world x+y"},
    {Eigen::Vector3d(-1, 1, 0).normalized(), kPi, "half turn about world x-y"},
    {Eigen::Vector3d::UnitX(), 0.0, "lifted without turning"},
};

void checkCandidates(const PolyhedronPtr& model, const std::vector<Pose>& candidates) {
  HANDEY_THROW_UNLESS(model != nullptr && !model->vertices().empty(), "", "model",
                      "the part has no geometry");
  HANDEY_THROW_UNLESS(!candidates.empty(), "", "candidates", "no candidate pose to look at");
  for (const Pose& pose : candidates) {
    HANDEY_THROW_UNLESS(pose.matrix().allFinite(), "", "candidates", "a pose is not finite");
  }
}

// The part's motion: its centre (the mean of the candidates' centres of mass) to the show
// point, turned there.
Pose showMotion(const PolyhedronPtr& model, const std::vector<Pose>& candidates,
                const Eigen::Vector3d& show_point, const Turn& turn) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Pose& pose : candidates) centre += pose * model->centerOfMass();
  centre /= static_cast<double>(candidates.size());
  Pose motion = Pose::Identity();
  motion.linear() = Eigen::AngleAxisd(turn.angle, turn.axis).toRotationMatrix();
  motion.translation() = show_point - motion.linear() * centre;
  return motion;
}

// The noise-free maps of each candidate moved by `motion`, with `held` (what moves with the
// part, already moved: the gripper holding it), in the image window where any candidate
// appears (or the whole of `camera` without `crop`). Dropouts at grazing angles are kept: the
// sensor has them too.
std::vector<DepthMap> predictions(const PolyhedronPtr& model, const std::vector<Pose>& candidates,
                                  const Pose& motion, const CameraModel& camera,
                                  CameraModel* window, bool crop = true,
                                  const std::vector<SimMesh>& held = {}) {
  std::vector<SimMesh> solids;
  for (const Pose& pose : candidates) solids.push_back(SimMesh{model, motion * pose, false});
  *window = crop ? cropToSolids(camera, solids) : camera;
  RangeSimOptions exact;
  exact.noise_sigma = 0.0;
  std::vector<DepthMap> maps;
  for (const SimMesh& solid : solids) {
    std::vector<SimMesh> scene = held;
    scene.push_back(solid);
    maps.push_back(RangeFinderSim(scene, 0.0).render(*window, exact));
  }
  return maps;
}

// The noise-free map of the held solids alone (empty when there are none).
DepthMap heldMap(const std::vector<SimMesh>& held_moved, const CameraModel& camera) {
  if (held_moved.empty()) return DepthMap(camera);
  RangeSimOptions exact;
  exact.noise_sigma = 0.0;
  return RangeFinderSim(held_moved, 0.0).render(camera, exact);
}

// The map's pixels in the window where the solids at `poses` appear, `margin` pixels wider.
DepthMap cropMap(const DepthMap& map, const std::vector<Pose>& poses, const PolyhedronPtr& model,
                 int margin) {
  std::vector<SimMesh> solids;
  for (const Pose& pose : poses) solids.push_back(SimMesh{model, pose, false});
  CameraModel window = cropToSolids(map.camera(), solids);
  if (window.width <= 1) return DepthMap(window);
  const int u0 = std::max(0, static_cast<int>(std::lround(map.camera().cx - window.cx)) - margin);
  const int v0 = std::max(0, static_cast<int>(std::lround(map.camera().cy - window.cy)) - margin);
  const int u1 = std::min(map.width() - 1, u0 + window.width - 1 + 2 * margin);
  const int v1 = std::min(map.height() - 1, v0 + window.height - 1 + 2 * margin);
  window.width = u1 - u0 + 1;
  window.height = v1 - v0 + 1;
  window.cx = map.camera().cx - u0;
  window.cy = map.camera().cy - v0;
  DepthMap out(window);
  for (int v = 0; v < window.height; ++v) {
    for (int u = 0; u < window.width; ++u) out.at(u, v) = map.at(u + u0, v + v0);
  }
  return out;
}

// The points of a map at the part's depth near a predicted pose, in the world: every other
// pixel of each row and column (enough for six unknowns, a quarter of the work), without
// those of the held solids (`held`: their map in the same camera).
std::vector<Eigen::Vector3d> pointsNear(const DepthMap& map, double deepest, const DepthMap& held) {
  std::vector<Eigen::Vector3d> points;
  for (int v = 0; v < map.height(); v += 2) {
    for (int u = 0; u < map.width(); u += 2) {
      if (!map.valid(u, v) || !(map.at(u, v) < deepest)) continue;
      if (held.valid(u, v) && std::abs(held.at(u, v) - map.at(u, v)) < 0.005) continue;
      points.push_back(map.pointWorld(u, v));
    }
  }
  return points;
}

// A pose (world) fitted to points seen of the part in free space (held in the hand): point to
// plane iterative closest points against the model's triangles that face the sensor, damped
// (what the points leave free stays put), points farther than 1 cm from the surface ignored.
// The start when the fit runs away (beyond SamePoseTolerance's default).
Pose fitToPoints(const Polyhedron& model, const Pose& start,
                 const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& eye) {
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  if (points.size() < 12) return start;
  const auto& vertices = model.vertices();
  const auto& triangles = model.triangles();
  std::vector<Eigen::Vector3d> normals;
  for (const Eigen::Vector3i& t : triangles) {
    normals.push_back(
        (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).normalized());
  }
  Pose pose = start;
  double gate = 0.02;  // m: points farther from the surface are not the part's
  for (int iter = 0; iter < 30; ++iter) {
    const Pose inverse = pose.inverse();
    const Eigen::Vector3d eye_model = inverse * eye;
    Matrix6d a = Matrix6d::Zero();
    Vector6d g = Vector6d::Zero();
    int used = 0;
    std::vector<double> residuals;
    for (const Eigen::Vector3d& p : points) {
      const Eigen::Vector3d q = inverse * p;
      double best = gate * gate;
      Eigen::Vector3d closest, normal;
      bool found = false;
      for (size_t t = 0; t < triangles.size(); ++t) {
        const Eigen::Vector3d& v0 = vertices[triangles[t][0]];
        if (normals[t].dot(eye_model - v0) <= 0.0) continue;  // faces away from the sensor
        const Eigen::Vector3d c =
            closestPointOnTriangle(q, v0, vertices[triangles[t][1]], vertices[triangles[t][2]]);
        const double d2 = (q - c).squaredNorm();
        if (d2 < best) best = d2, closest = c, normal = normals[t], found = true;
      }
      if (!found) continue;
      // In the world: residual n . (p - c) for a small motion [w, v] of the part.
      const Eigen::Vector3d n = pose.linear() * normal;
      const Eigen::Vector3d c = pose * closest;
      const double r = n.dot(p - c);
      Vector6d j;
      j << c.cross(n), n;  // d(n . (p - (c + w x c + v))) = -(c x n) . w - n . v
      const double weight = std::abs(r) < 0.002 ? 1.0 : 0.002 / std::abs(r);  // Huber
      a += weight * j * j.transpose();
      g += weight * j * r;
      residuals.push_back(std::sqrt(best));
      ++used;
    }
    if (used < 12) break;
    // The gate closes on the fit: three times the median distance, at least 3 mm.
    std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
    gate = std::clamp(3.0 * residuals[residuals.size() / 2], 0.003, gate);
    a.diagonal().array() += 1e-6 * used;  // damping: directions the points leave free stay
    const Vector6d step = a.ldlt().solve(g);
    if (!step.allFinite()) break;
    Pose delta = Pose::Identity();
    const double angle = step.head<3>().norm();
    if (angle > 1e-12) delta.linear() = Eigen::AngleAxisd(angle, step.head<3>() / angle).matrix();
    delta.translation() = step.tail<3>();
    // The motion about the world origin that the linearisation describes.
    pose = delta * pose;
    if (angle < 1e-5 && step.tail<3>().norm() < 1e-6) break;
  }
  return samePose(start, pose, {}, SamePoseTolerance{}) ? pose : start;
}

}  // namespace

Eigen::Vector3d showPointAbove(const DepthMap& map, const SearchRegion& region, double clearance) {
  HANDEY_THROW_UNLESS(map.validCount() > 0, "", "depth", "the map has no valid pixel");
  double highest = region.min.z();
  for (int v = 0; v < map.height(); ++v) {
    for (int u = 0; u < map.width(); ++u) {
      if (!map.valid(u, v)) continue;
      const Eigen::Vector3d p = map.pointWorld(u, v);
      if (p.x() >= region.min.x() && p.x() <= region.max.x() && p.y() >= region.min.y() &&
          p.y() <= region.max.y()) {
        highest = std::max(highest, p.z());
      }
    }
  }
  Eigen::Vector3d point = 0.5 * (region.min + region.max);
  point.z() = highest + clearance;
  return point;
}

GripperHold gripperHolding(const Gripper& gripper, const Polyhedron& model, const Pose& part_pose) {
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector3d& v : model.vertices()) points.push_back(part_pose * v);
  auto extent = [&](const Eigen::Vector3d& axis) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const Eigen::Vector3d& p : points) {
      lo = std::min(lo, axis.dot(p));
      hi = std::max(hi, axis.dot(p));
    }
    return std::pair<double, double>(lo, hi);
  };
  // The narrowest horizontal width of a polyhedron is across a direction perpendicular to one
  // of its edges seen from above (rotating calipers); every 15 degrees besides.
  std::vector<Eigen::Vector3d> directions;
  for (int k = 0; k < 12; ++k) {
    directions.emplace_back(std::cos(k * kPi / 12.0), std::sin(k * kPi / 12.0), 0.0);
  }
  for (const Edge& edge : model.edges()) {
    Eigen::Vector3d run = part_pose.linear() * (edge.p1 - edge.p0);
    run.z() = 0.0;
    if (run.norm() > 1e-6) directions.push_back(Eigen::Vector3d::UnitZ().cross(run).normalized());
  }
  double width = std::numeric_limits<double>::infinity();
  Eigen::Vector3d across = Eigen::Vector3d::UnitX();
  for (const Eigen::Vector3d& d : directions) {
    const auto [lo, hi] = extent(d);
    const double w = hi - lo;
    if (w >= gripper.openingMin() - 1e-6 && w <= gripper.openingMax() + 1e-6 && w < width) {
      width = w;
      across = d;
    }
  }
  GripperHold hold;
  if (!std::isfinite(width)) return hold;
  const Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d along = Eigen::Vector3d::UnitZ().cross(across);
  const auto [d_lo, d_hi] = extent(across);
  const auto [e_lo, e_hi] = extent(along);
  const auto [z_lo, z_hi] = extent(Eigen::Vector3d::UnitZ());
  // G: z the approach (down), y the closing direction; the finger tips at middle height.
  Pose g = Pose::Identity();
  g.linear().col(0) = across.cross(down);
  g.linear().col(1) = across;
  g.linear().col(2) = down;
  g.translation() = 0.5 * (d_lo + d_hi) * across + 0.5 * (e_lo + e_hi) * along +
                    (0.5 * (z_lo + z_hi) + gripper.length()) * Eigen::Vector3d::UnitZ();
  hold.ok = true;
  hold.gripper = g;
  hold.opening = gripper.clampOpening(width);
  for (const GripperBox& box : gripper.boxes(hold.opening)) {
    hold.solids.push_back(
        SimMesh{std::make_shared<Polyhedron>(Polyhedron::box(box.size)), g * box.pose, false});
  }
  return hold;
}

SecondLookOptions lookOptionsFor(const Scene& scene, const Localizer& localizer,
                                 const DepthMap& map, const SearchRegion& region,
                                 const Pose& answer, IkSolverPtr ik) {
  SecondLookOptions options;
  options.show_point = showPointAbove(map, region, 0.12);
  options.symmetries = localizer.symmetries();
  const GripperHold hold = gripperHolding(Gripper(scene.gripper), localizer.model(), answer);
  options.held = hold.solids;
  if (hold.ok && !scene.robot.urdf.empty()) {
    if (!ik) ik = IkSolver::create(loadSceneArm(scene, false));
    const Pose grip_tool = hold.gripper * scene.gripper.mount_pose.inverse();
    options.feasible = [ik, grip_tool](const Pose& motion) {
      return ik->solve(motion * grip_tool).ok();
    };
  }
  return options;
}

bool samePose(const Pose& a, const Pose& b, const std::vector<Pose>& symmetries,
              const SamePoseTolerance& tolerance) {
  const PoseError e = symmetricPoseError(a, b, symmetries);
  return e.translation <= tolerance.translation && e.rotation <= tolerance.rotation;
}

std::vector<int> poseGroups(const std::vector<Pose>& candidates,
                            const std::vector<Pose>& symmetries,
                            const SamePoseTolerance& tolerance) {
  std::vector<int> group(candidates.size());
  for (size_t i = 0; i < candidates.size(); ++i) {
    group[i] = static_cast<int>(i);
    for (size_t j = 0; j < i; ++j) {
      if (group[j] == static_cast<int>(j) &&
          samePose(candidates[j], candidates[i], symmetries, tolerance)) {
        group[i] = static_cast<int>(j);
        break;
      }
    }
  }
  return group;
}

std::vector<Pose> lookCandidates(const LocateReport& report) {
  std::vector<Pose> out;
  if (!report.found) return out;
  out.push_back(report.best.model_in_world);
  for (const PoseHypothesis& h : report.alternatives) out.push_back(h.model_in_world);
  return out;
}

int distinctPoses(const std::vector<Pose>& candidates, const std::vector<Pose>& symmetries,
                  const SamePoseTolerance& tolerance) {
  const std::vector<int> group = poseGroups(candidates, symmetries, tolerance);
  int distinct = 0;
  for (size_t k = 0; k < group.size(); ++k) distinct += group[k] == static_cast<int>(k);
  return distinct;
}

SecondLookPlan planSecondLook(const Localizer& localizer, const std::vector<Pose>& candidates,
                              const CameraModel& camera, const SecondLookOptions& options) {
  const PolyhedronPtr& model = localizer.sharedModel();
  checkCandidates(model, candidates);
  HANDEY_THROW_UNLESS(options.show_point.allFinite(), "", "show_point", "is not finite");
  const Eigen::Vector3d eye = camera.pose.translation();
  // Candidates grouped into distinct poses: only pairs of groups need telling apart.
  const std::vector<int> group = poseGroups(candidates, options.symmetries, options.same);
  std::vector<std::vector<size_t>> members(candidates.size());
  for (size_t i = 0; i < candidates.size(); ++i) members[group[i]].push_back(i);
  std::vector<size_t> groups;
  for (size_t g = 0; g < candidates.size(); ++g) {
    if (!members[g].empty()) groups.push_back(g);
  }
  SecondLookPlan plan;
  plan.pairs = static_cast<int>(groups.size() * (groups.size() - 1) / 2);
  if (plan.pairs == 0) return plan;
  for (const Turn& turn : kTurns) {
    ++plan.turns_considered;
    Pose motion = showMotion(model, candidates, options.show_point, turn);
    if (options.feasible && !options.feasible(motion)) {
      bool reached = false;
      for (const Eigen::Vector3d& offset : options.show_offsets) {
        motion = showMotion(model, candidates, options.show_point + offset, turn);
        if (options.feasible(motion)) {
          reached = true;
          break;
        }
      }
      if (!reached) {
        ++plan.turns_infeasible;
        continue;
      }
    }
    const std::vector<SimMesh> held = movedBy(options.held, motion);
    CameraModel window;
    const std::vector<DepthMap> maps =
        predictions(model, candidates, motion, camera, &window, true, held);
    if (window.width <= 1 || maps.front().validCount() == 0) continue;  // not in view
    const DepthMap held_map = heldMap(held, window);
    std::vector<std::vector<Eigen::Vector3d>> points(candidates.size());
    // What the look would show of a and b: b fitted to a's map, as resolveSecondLook() fits
    // each candidate to the map it gets. Candidates that differ only by the first map's
    // uncertainty (a few millimetres along a hidden direction) are not told apart by it.
    auto difference = [&](size_t a, size_t b) {
      const int unfitted = viewDifference(maps[a], maps[b], 1, options.difference_tolerance);
      if (unfitted < options.min_difference_px) return unfitted;
      if (points[a].empty()) {
        points[a] = pointsNear(maps[a], std::numeric_limits<double>::infinity(), held_map);
      }
      const Pose fitted_pose = fitToPoints(*model, motion * candidates[b], points[a], eye);
      CameraModel same_window;
      const std::vector<DepthMap> fitted =
          predictions(model, {fitted_pose}, Pose::Identity(), window, &same_window, false, held);
      return std::min(unfitted,
                      viewDifference(maps[a], fitted.front(), 1, options.difference_tolerance));
    };
    int told_apart = 0, smallest = std::numeric_limits<int>::max();
    for (size_t gi = 0; gi < groups.size(); ++gi) {
      for (size_t gj = gi + 1; gj < groups.size(); ++gj) {
        // Two groups are told apart when no member of one can be fitted to look like a member
        // of the other (the fit of a single member can stop in a local minimum).
        int d = std::numeric_limits<int>::max();
        for (size_t a : members[groups[gi]]) {
          for (size_t b : members[groups[gj]]) {
            if (d < options.min_difference_px) break;
            d = std::min(d, difference(a, b));
          }
        }
        if (d >= options.min_difference_px) {
          ++told_apart;
          smallest = std::min(smallest, d);
        }
      }
    }
    // Most pairs told apart first; among those, the clearest smallest difference.
    if (told_apart > plan.pairs_told_apart ||
        (told_apart == plan.pairs_told_apart && told_apart > 0 && smallest > plan.difference_px)) {
      plan.pairs_told_apart = told_apart;
      plan.difference_px = smallest;
      plan.motion = motion;
      plan.turn = turn.name;
    }
  }
  plan.informative = plan.pairs_told_apart > 0;
  return plan;
}

SecondLookVerdict resolveSecondLook(const Localizer& localizer, const std::vector<Pose>& candidates,
                                    const Pose& motion, const DepthMap& second,
                                    const ResolveOptions& options,
                                    const std::vector<SimMesh>& held) {
  const PolyhedronPtr& model = localizer.sharedModel();
  checkCandidates(model, candidates);
  HANDEY_THROW_UNLESS(motion.matrix().allFinite(), "", "motion", "is not finite");
  HANDEY_THROW_UNLESS(second.validCount() > 0, "", "depth", "the map has no valid pixel");
  const double sigma = std::max(options.noise_sigma, 0.0005);
  // Residuals are weighed with the sensor's noise and what is left of the pose's error after
  // refinement: with the noise alone, a candidate a fraction of a millimetre off would lose to
  // a wrong one that fits the few pixels where they differ no worse.
  const double spread = std::hypot(sigma, options.pose_spread);

  // The part of the map where the candidates can be (with room for refinement).
  std::vector<Pose> predicted;
  for (const Pose& pose : candidates) predicted.push_back(motion * pose);
  const DepthMap window = cropMap(second, predicted, model, 10);

  // Each candidate fitted to the map's points at the part's depth, in free space (the part is
  // in the hand).
  double nearest_far = 0.0;  // beyond this a return is the background
  {
    CameraModel unused;
    for (const DepthMap& map :
         predictions(model, predicted, Pose::Identity(), window.camera(), &unused, false)) {
      for (float z : map.data()) nearest_far = std::max(nearest_far, static_cast<double>(z));
    }
  }
  const std::vector<SimMesh> held_moved = movedBy(held, motion);
  const std::vector<Eigen::Vector3d> points =
      pointsNear(window, nearest_far + 0.02, heldMap(held_moved, window.camera()));
  // Each candidate as predicted and as fitted (poses 2k and 2k + 1): the fit follows the faces
  // and can slide where they leave it free, the cost also weighs the outline; the better of
  // the two stands for the candidate.
  std::vector<Pose> poses;
  for (const Pose& start : predicted) {
    poses.push_back(start);
    poses.push_back(fitToPoints(*model, start, points, second.camera().pose.translation()));
  }

  CameraModel crop;
  const std::vector<DepthMap> maps =
      predictions(model, poses, Pose::Identity(), second.camera(), &crop, true, held_moved);
  const int u0 = static_cast<int>(std::lround(second.camera().cx - crop.cx));
  const int v0 = static_cast<int>(std::lround(second.camera().cy - crop.cy));
  const double cap2 = options.cap_sigmas * options.cap_sigmas;

  // Nearer than this, a return is something at the part's depth (the part, or what hides it).
  double deepest = 0.0;
  for (const DepthMap& map : maps) {
    for (float z : map.data()) deepest = std::max(deepest, static_cast<double>(z));
  }
  deepest += 0.02;

  SecondLookVerdict verdict;
  // Per pose and compared pixel, the robust squared residual.
  std::vector<std::vector<float>> residual(poses.size());
  std::vector<std::pair<int, int>> compared;  // (u, v) in the crop
  for (int v = 0; v < crop.height; ++v) {
    for (int u = 0; u < crop.width; ++u) {
      bool any = false;
      for (const DepthMap& map : maps) any = any || map.valid(u, v);
      const int su = u + u0, sv = v + v0;
      if (!any || su < 0 || sv < 0 || su >= second.width() || sv >= second.height()) continue;
      compared.emplace_back(u, v);
      const double observed = second.at(su, sv);
      for (size_t k = 0; k < maps.size(); ++k) {
        // The best agreement within one pixel: an outline a pixel off (a millimetre or two of
        // pose error) is not evidence against a candidate, a hidden detail is.
        double r2 = cap2;
        for (int dv = -1; dv <= 1; ++dv) {
          for (int du = -1; du <= 1; ++du) {
            const int uu = u + du, vv = v + dv;
            const double expected = uu >= 0 && vv >= 0 && uu < crop.width && vv < crop.height
                                        ? maps[k].at(uu, vv)
                                        : 0.0;
            double here = 0.0;
            if (expected > 0.0 && observed > 0.0) {
              here = std::min(cap2, std::pow((observed - expected) / spread, 2));
            } else if (expected > 0.0) {
              here = 1.0;  // no return where the part should be: a dropout tells little
            } else if (observed > 0.0 && observed < deepest) {
              here = cap2;  // something at the part's depth where this candidate has nothing
            }
            r2 = std::min(r2, here);
          }
        }
        residual[k].push_back(static_cast<float>(r2));
      }
    }
  }
  verdict.pixels = static_cast<int>(compared.size());
  std::vector<size_t> pose_of(candidates.size());  // the better of predicted and fitted
  for (size_t k = 0; k < candidates.size(); ++k) {
    double c[2] = {0.0, 0.0};
    for (int f = 0; f < 2; ++f) {
      for (float r2 : residual[2 * k + f]) c[f] += r2;
    }
    pose_of[k] = c[1] < c[0] ? 2 * k + 1 : 2 * k;
    verdict.cost.push_back(std::min(c[0], c[1]));
    verdict.shown.push_back(poses[pose_of[k]]);
  }

  // Distinct poses: each stands by its best member. Two of them are weighed only on the pixels
  // where their predictions differ (beyond a one-pixel shift and the depth tolerance): over
  // the rest a small pose error, not the pose, decides. One that explains those pixels worse
  // by the gap is ruled out; where they differ in too few pixels, this look cannot tell them
  // apart and both stay.
  const std::vector<int> group = poseGroups(candidates, localizer.symmetries(), options.same);
  std::vector<int> groups;
  std::vector<size_t> best_member;
  for (size_t g = 0; g < candidates.size(); ++g) {
    if (group[g] != static_cast<int>(g)) continue;
    size_t member = g;
    for (size_t k = 0; k < candidates.size(); ++k) {
      if (group[k] == static_cast<int>(g) && verdict.cost[k] < verdict.cost[member]) member = k;
    }
    groups.push_back(static_cast<int>(g));
    best_member.push_back(member);
  }
  auto agrees = [&](const DepthMap& a, const DepthMap& b, int u, int v) {
    const double da = a.at(u, v);
    for (int dv = -1; dv <= 1; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= crop.width || vv >= crop.height) continue;
        const double db = b.at(uu, vv);
        if ((da > 0.0) == (db > 0.0) &&
            (da <= 0.0 || std::abs(da - db) <= options.difference_tolerance)) {
          return true;
        }
      }
    }
    return false;
  };
  std::vector<bool> ruled_out(groups.size(), false);
  for (size_t i = 0; i < groups.size(); ++i) {
    for (size_t j = i + 1; j < groups.size(); ++j) {
      const size_t pi = pose_of[best_member[i]], pj = pose_of[best_member[j]];
      int differing = 0;
      double ci = 0.0, cj = 0.0;
      for (size_t n = 0; n < compared.size(); ++n) {
        const auto [u, v] = compared[n];
        if (agrees(maps[pi], maps[pj], u, v) && agrees(maps[pj], maps[pi], u, v)) continue;
        ++differing;
        ci += residual[pi][n];
        cj += residual[pj][n];
      }
      if (differing < options.min_difference_px) continue;
      if (cj - ci >= options.decisive_gap) ruled_out[j] = true;
      if (ci - cj >= options.decisive_gap) ruled_out[i] = true;
    }
  }
  int best_group = -1;
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < groups.size(); ++i) {
    if (ruled_out[i]) continue;
    verdict.remaining.push_back(groups[i]);
    if (verdict.cost[best_member[i]] < best) {
      best = verdict.cost[best_member[i]];
      best_group = groups[i];
    }
  }
  if (verdict.remaining.empty()) {  // every one beaten by another somewhere: keep the cheapest
    for (size_t i = 0; i < groups.size(); ++i) {
      if (verdict.cost[best_member[i]] < best) {
        best = verdict.cost[best_member[i]];
        best_group = groups[i];
      }
    }
    verdict.remaining.push_back(best_group);
  }
  verdict.chosen = best_group;
  verdict.decisive = verdict.remaining.size() == 1;
  return verdict;
}

LookSequence lookAgain(const Localizer& localizer, const std::vector<Pose>& candidates,
                       const CameraModel& camera, const SecondLookOptions& plan_options,
                       const ResolveOptions& resolve_options, int max_looks,
                       const std::function<DepthMap(const Pose& motion)>& acquire) {
  checkCandidates(localizer.sharedModel(), candidates);
  LookSequence sequence;
  // Open candidates, by index into `candidates`, one per distinct pose.
  const std::vector<int> group = poseGroups(candidates, plan_options.symmetries, plan_options.same);
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (group[i] == static_cast<int>(i)) sequence.remaining.push_back(static_cast<int>(i));
  }
  while (sequence.remaining.size() > 1 && sequence.looks < max_looks) {
    std::vector<Pose> open;
    for (int i : sequence.remaining) open.push_back(candidates[i]);
    const SecondLookPlan plan = planSecondLook(localizer, open, camera, plan_options);
    sequence.turns_infeasible += plan.turns_infeasible;
    if (!plan.informative) break;
    const DepthMap map = acquire(plan.motion);
    ++sequence.looks;
    sequence.turns.push_back(plan.turn);
    const SecondLookVerdict verdict =
        resolveSecondLook(localizer, open, plan.motion, map, resolve_options, plan_options.held);
    std::vector<int> kept;
    for (int k : verdict.remaining) kept.push_back(sequence.remaining[k]);
    // Looks that rule nothing out would repeat: stop.
    const bool progress = kept.size() < sequence.remaining.size();
    sequence.remaining = kept;
    if (!progress) break;
  }
  sequence.settled = sequence.remaining.size() == 1;
  sequence.answer = sequence.remaining.empty() ? 0 : sequence.remaining.front();
  return sequence;
}

}  // namespace handey
