#include "core/planning/approach_planner.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <random>

#include "core/common/error.hpp"
#include "core/robot/gripper.hpp"

namespace handey {

std::vector<Eigen::Vector3d> depthMapPoints(const DepthMap& map, int stride) {
  HANDEY_THROW_UNLESS(stride >= 1, "", "stride", "must be >= 1, got " + std::to_string(stride));
  std::vector<Eigen::Vector3d> out;
  out.reserve(static_cast<size_t>(map.validCount()) / static_cast<size_t>(stride * stride) + 1);
  for (int v = 0; v < map.height(); v += stride) {
    for (int u = 0; u < map.width(); u += stride) {
      if (map.at(u, v) > 0.0f) out.push_back(map.pointWorld(u, v));
    }
  }
  return out;
}

std::vector<Eigen::Vector3d> surfacePoints(const Polyhedron& shape, const Pose& pose,
                                           double spacing, const Eigen::AlignedBox3d& within) {
  HANDEY_THROW_UNLESS(std::isfinite(spacing) && spacing > 0.0, shape.source(), "spacing",
                      "must be > 0, got " + std::to_string(spacing));
  HANDEY_THROW_UNLESS(pose.matrix().allFinite(), shape.source(), "pose", "not finite");
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3i& t : shape.triangles()) {
    const Eigen::Vector3d a = pose * shape.vertices()[t[0]];
    const Eigen::Vector3d b = pose * shape.vertices()[t[1]];
    const Eigen::Vector3d c = pose * shape.vertices()[t[2]];
    Eigen::AlignedBox3d box(a);
    box.extend(b);
    box.extend(c);
    if (!box.intersects(within)) continue;
    // A grid over the whole triangle, keeping what falls inside the box (a table's triangle
    // is metres long: only the part near the grasp matters).
    const int n = std::max(
        1, static_cast<int>(std::ceil(std::max((b - a).norm(), (c - a).norm()) / spacing)));
    HANDEY_THROW_UNLESS(n <= 100000, shape.source(), "spacing",
                        "too fine for a triangle of the shape (" + std::to_string(n) + " steps)");
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; i + j <= n; ++j) {
        const Eigen::Vector3d p =
            a + (b - a) * (static_cast<double>(i) / n) + (c - a) * (static_cast<double>(j) / n);
        if (within.contains(p)) out.push_back(p);
      }
    }
  }
  return out;
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// A gripper part as the plane sees it: a rectangle in the grip point's frame (x across, z along
// the approach) and the slab(s) of the normal coordinate y it sweeps.
struct PlanePart {
  const char* name;
  double hx = 0.0, z0 = 0.0, z1 = 0.0;
  std::vector<std::pair<double, double>> slabs;  // y intervals
  std::vector<Eigen::Vector2d> samples;          // (x, z) over the rectangle
};

// Distance (m) from each cell to the nearest obstacle point of one part's slab, over a grid
// in the plane's (x, z).
struct Field {
  double x0 = 0.0, z0 = 0.0, res = 0.001;
  int w = 0, h = 0;
  cv::Mat dist;  // CV_32F, metres; large where there is no point at all
  double at(double x, double z) const {
    const int i = static_cast<int>(std::floor((x - x0) / res));
    const int j = static_cast<int>(std::floor((z - z0) / res));
    if (i < 0 || j < 0 || i >= w || j >= h) return 0.0;  // off the grid: treated as blocked
    return dist.at<float>(j, i);
  }
  Eigen::Vector2d gradient(double x, double z) const {
    return {(at(x + res, z) - at(x - res, z)) / (2 * res),
            (at(x, z + res) - at(x, z - res)) / (2 * res)};
  }
};

struct Clearance {
  double distance = std::numeric_limits<double>::infinity();  // smallest over the parts
  std::array<double, 3> part{};
  std::array<Eigen::Vector2d, 3> closest{};  // the sample (plane coordinates) nearest a point
};

Eigen::Vector2d placeSample(const PlaneConfig& c, const Eigen::Vector2d& s) {
  // A turn by theta about the plane's y axis: x' = cos x + sin z, z' = -sin x + cos z.
  const double ct = std::cos(c.theta), st = std::sin(c.theta);
  return {c.x + ct * s.x() + st * s.y(), c.z - st * s.x() + ct * s.y()};
}

class PlaneWorld {
 public:
  PlaneWorld(std::vector<PlanePart> parts, std::vector<Field> fields, double length)
      : parts_(std::move(parts)), fields_(std::move(fields)), length_(length) {}

  Clearance clearance(const PlaneConfig& c) const {
    Clearance out;
    for (size_t k = 0; k < parts_.size(); ++k) {
      double best = std::numeric_limits<double>::infinity();
      Eigen::Vector2d where = Eigen::Vector2d::Zero();
      for (const Eigen::Vector2d& s : parts_[k].samples) {
        const Eigen::Vector2d p = placeSample(c, s);
        const double d = fields_[k].at(p.x(), p.y());
        if (d < best) {
          best = d;
          where = p;
        }
      }
      out.part[k] = best;
      out.closest[k] = where;
      out.distance = std::min(out.distance, best);
    }
    return out;
  }

  // Generalized force (x, z, theta scaled by the gripper length) pushing the parts away from
  // their nearest points, for those nearer than the influence distance.
  Eigen::Vector3d repulsion(const PlaneConfig& c, const Clearance& cl, double clearance,
                            double influence) const {
    Eigen::Vector3d force = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < parts_.size(); ++k) {
      const double d = cl.part[k] - clearance;
      if (d >= influence - clearance) continue;
      const double e = std::max(d, 1e-4);
      const double d0 = influence - clearance;
      const double magnitude = (1.0 / e - 1.0 / d0) / (e * e);
      const Eigen::Vector2d p = cl.closest[k];
      Eigen::Vector2d g = fields_[k].gradient(p.x(), p.y());
      if (g.norm() < 1e-9) continue;
      g.normalize();
      // dp/dtheta for the sample at p: the derivative of placeSample.
      const Eigen::Vector2d r = p - Eigen::Vector2d(c.x, c.z);
      const Eigen::Vector2d dp_dtheta(r.y(), -r.x());
      force += magnitude * Eigen::Vector3d(g.x(), g.y(), g.dot(dp_dtheta) / length_);
    }
    return force;
  }

  double length() const { return length_; }

 private:
  std::vector<PlanePart> parts_;
  std::vector<Field> fields_;
  double length_;
};

double goalDistance(const PlaneConfig& c, double length) {
  return std::sqrt(c.x * c.x + c.z * c.z + length * length * c.theta * c.theta);
}

}  // namespace

ApproachReport planApproach(const ApproachRequest& rq) {
  const auto t0 = std::chrono::steady_clock::now();
  ApproachReport report;
  HANDEY_THROW_UNLESS(rq.grasp.matrix().allFinite(), "", "grasp", "the grasp pose is not finite");
  HANDEY_THROW_UNLESS(std::isfinite(rq.step) && rq.step > 0.0, "", "step",
                      "must be > 0, got " + std::to_string(rq.step));
  HANDEY_THROW_UNLESS(std::isfinite(rq.clearance) && rq.clearance >= 0.0, "", "clearance",
                      "must be >= 0, got " + std::to_string(rq.clearance));
  HANDEY_THROW_UNLESS(std::isfinite(rq.influence) && rq.influence > rq.clearance, "", "influence",
                      "must be > clearance, got " + std::to_string(rq.influence));
  HANDEY_THROW_UNLESS(std::isfinite(rq.resolution) && rq.resolution > 0.0, "", "resolution",
                      "must be > 0, got " + std::to_string(rq.resolution));
  HANDEY_THROW_UNLESS(std::isfinite(rq.retreat) && rq.retreat > 0.0, "", "retreat",
                      "must be > 0, got " + std::to_string(rq.retreat));
  HANDEY_THROW_UNLESS(!std::isnan(rq.max_retreat) && rq.max_retreat > 0.0, "", "max_retreat",
                      "must be > 0, got " + std::to_string(rq.max_retreat));
  HANDEY_THROW_UNLESS(rq.max_steps > 0 && rq.max_escapes >= 0, "", "max_steps",
                      "max_steps must be > 0 and max_escapes >= 0");
  const Gripper gripper(rq.gripper);
  const double opening = gripper.clampOpening(rq.opening);
  const double length = gripper.length();
  const double grip_z = gripper.gripPoint().translation().z();

  // Where the path starts: backed away from the grasp against the approach until the grip point
  // leaves the region.
  const Eigen::Vector3d origin = rq.grasp.translation();
  const Eigen::Vector3d back = -rq.grasp.linear().col(2);
  double retreat = rq.retreat;
  const bool has_region = (rq.region.max.array() > rq.region.min.array()).all();
  if (has_region && rq.region.contains(origin)) {
    double t_exit = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      if (std::abs(back[a]) < 1e-12) continue;
      const double bound = back[a] > 0 ? rq.region.max[a] : rq.region.min[a];
      t_exit = std::min(t_exit, (bound - origin[a]) / back[a]);
    }
    if (std::isfinite(t_exit)) {
      retreat = std::max(std::min(t_exit, rq.max_retreat), 2.0 * rq.step);
    }
  }

  // The gripper's parts in the grip point's frame, and the slabs of y they sweep.
  std::vector<PlanePart> parts;
  {
    const double edge_sample = std::min(rq.resolution, 0.001);
    const double inner_sample = 0.004;
    auto makePart = [&](const char* name, int box, std::vector<std::pair<double, double>> slabs) {
      PlanePart p;
      p.name = name;
      const Eigen::Vector3d size = gripper.boxSize(box);
      const Eigen::Vector3d centre = gripper.boxPose(box, opening).translation();
      p.hx = 0.5 * size.x();
      p.z0 = centre.z() - 0.5 * size.z() - grip_z;
      p.z1 = centre.z() + 0.5 * size.z() - grip_z;
      p.slabs = std::move(slabs);
      // The outline densely (the nearest point is found there while nothing is inside), the
      // inside coarsely (a step never carries a point deeper in than the clearance).
      const int nx = std::max(2, static_cast<int>(std::ceil(size.x() / edge_sample)) + 1);
      const int nz = std::max(2, static_cast<int>(std::ceil(size.z() / edge_sample)) + 1);
      const int inner = std::max(1, static_cast<int>(std::round(inner_sample / edge_sample)));
      for (int i = 0; i < nx; ++i) {
        for (int j = 0; j < nz; ++j) {
          const bool outline = i == 0 || j == 0 || i == nx - 1 || j == nz - 1;
          if (!outline && (i % inner != 0 || j % inner != 0)) continue;
          p.samples.emplace_back(-p.hx + 2.0 * p.hx * i / (nx - 1),
                                 p.z0 + (p.z1 - p.z0) * j / (nz - 1));
        }
      }
      return p;
    };
    const double hs = 0.5 * gripper.boxSize(Gripper::kForceSensor).y();
    const double hc = 0.5 * gripper.boxSize(Gripper::kCrossPiece).y();
    const double fy = gripper.boxSize(Gripper::kFingerLeft).y();
    parts.push_back(makePart("force sensor", Gripper::kForceSensor, {{-hs, hs}}));
    parts.push_back(makePart("cross-piece", Gripper::kCrossPiece, {{-hc, hc}}));
    parts.push_back(
        makePart("fingers", Gripper::kFingerLeft,
                 {{0.5 * opening, 0.5 * opening + fy}, {-0.5 * opening - fy, -0.5 * opening}}));
  }

  // The grid over the plane that every configuration of the search stays in.
  const double detour = 0.12;
  const double x_half = length + detour + rq.influence;
  const double z_lo = -retreat - length - rq.influence - 0.02;
  const double z_hi = length + rq.influence + 0.02;
  const int w = static_cast<int>(std::ceil(2.0 * x_half / rq.resolution));
  const int h = static_cast<int>(std::ceil((z_hi - z_lo) / rq.resolution));
  HANDEY_THROW_UNLESS(static_cast<double>(w) * h < 4e7, "", "resolution",
                      "the grasp plane's grid would have " + std::to_string(w) + " x " +
                          std::to_string(h) + " cells; use a coarser resolution");
  const Pose to_plane = rq.grasp.inverse();
  std::vector<cv::Mat> occupied(parts.size());
  for (auto& m : occupied) m = cv::Mat(h, w, CV_8U, cv::Scalar(255));
  for (const Eigen::Vector3d& q : rq.points) {
    HANDEY_THROW_UNLESS(q.allFinite(), "", "points", "an obstacle point is not finite");
    const Eigen::Vector3d p = to_plane * q;
    const int i = static_cast<int>(std::floor((p.x() + x_half) / rq.resolution));
    const int j = static_cast<int>(std::floor((p.z() - z_lo) / rq.resolution));
    if (i < 0 || j < 0 || i >= w || j >= h) continue;
    bool any = false;
    for (size_t k = 0; k < parts.size(); ++k) {
      for (const auto& [lo, hi] : parts[k].slabs) {
        if (p.y() >= lo - rq.clearance && p.y() <= hi + rq.clearance) {
          occupied[k].at<uint8_t>(j, i) = 0;
          any = true;
        }
      }
    }
    report.obstacle_points += any ? 1 : 0;
  }
  std::vector<Field> fields(parts.size());
  for (size_t k = 0; k < parts.size(); ++k) {
    Field& f = fields[k];
    f.x0 = -x_half;
    f.z0 = z_lo;
    f.res = rq.resolution;
    f.w = w;
    f.h = h;
    cv::distanceTransform(occupied[k], f.dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    f.dist *= rq.resolution;
  }
  const PlaneWorld world(parts, fields, length);
  // The fields' distances are between cell centres: up to sqrt(2) cells off, kept on the safe
  // side.
  const double need = rq.clearance + 1.5 * rq.resolution;
  auto free = [&](const PlaneConfig& c) { return world.clearance(c).distance >= need; };
  auto blocking = [&](const PlaneConfig& c) {
    const Clearance cl = world.clearance(c);
    size_t k = 0;
    for (size_t i = 1; i < parts.size(); ++i) k = cl.part[i] < cl.part[k] ? i : k;
    return std::string(parts[k].name);
  };
  auto finish = [&]() {
    if (report.stage.status != StageStatus::Timeout &&
        report.stage.status != StageStatus::Cancelled)
      report.stage.status = report.ok ? StageStatus::Ok : StageStatus::NoSolution;
    report.stage.timing.total_ms = msSince(t0);
    return report;
  };

  if (rq.stop.stopNow()) {
    report.stage.finish(rq.stop.status(), "stopped before the search");
    return finish();
  }
  const PlaneConfig goal{0.0, 0.0, 0.0};
  if (!free(goal)) {
    report.stage.reason = "the gripper's " + blocking(goal) + " at the grasp is within " +
                          std::to_string(1000.0 * rq.clearance) + " mm of a depth point";
    return finish();
  }
  PlaneConfig start{0.0, -retreat, 0.0};
  if (!free(start)) {
    report.stage.reason = "the start of the approach (" + std::to_string(1000.0 * retreat) +
                          " mm back from the grasp) is blocked at the gripper's " + blocking(start);
    return finish();
  }

  // A straight stretch in the plane that stays clear.
  auto segmentFree = [&](const PlaneConfig& a, const PlaneConfig& b) {
    const double len = goalDistance({b.x - a.x, b.z - a.z, b.theta - a.theta}, length);
    const int n = std::max(1, static_cast<int>(std::ceil(len / (0.5 * rq.step))));
    for (int k = 1; k < n; ++k) {
      const double t = static_cast<double>(k) / n;
      if (!free(
              {a.x + t * (b.x - a.x), a.z + t * (b.z - a.z), a.theta + t * (b.theta - a.theta)})) {
        return false;
      }
    }
    return true;
  };
  // Descent on the potential, with random walks out of local minima.
  std::mt19937_64 rng(rq.seed);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::vector<PlaneConfig> path{start};
  PlaneConfig c = start;
  double best = goalDistance(c, length);
  int since_progress = 0;
  const double attract = 1.0 / (rq.influence * rq.influence);
  auto clampToGrid = [&](PlaneConfig& q) {
    q.x = std::clamp(q.x, -detour, detour);
    q.z = std::clamp(q.z, -retreat - 0.02, 0.02);
    q.theta = std::clamp(q.theta, -kPi / 2, kPi / 2);
  };
  bool reached = false;
  for (int s = 0; s < rq.max_steps; ++s) {
    if (s % 25 == 0 && rq.stop.stopNow()) {
      report.stage.finish(rq.stop.status(), "stopped after " + std::to_string(s) + " steps");
      return finish();
    }
    ++report.steps;
    const double dist = goalDistance(c, length);
    // Straight in when nothing is in the way (the usual case, and the way into a grasp whose
    // fingers sit near the table, where the field's pull and push balance short of the goal).
    if (dist <= rq.step || (s % 25 == 0 && segmentFree(c, goal))) {
      path.push_back(goal);
      reached = true;
      break;
    }
    const Clearance cl = world.clearance(c);
    const Eigen::Vector3d pull = -attract * Eigen::Vector3d(c.x, c.z, length * c.theta);
    const Eigen::Vector3d push = world.repulsion(c, cl, rq.clearance, rq.influence);
    // Repulsion weighted by influence^3: it dominates within a few millimetres of a point and
    // fades to a nudge at the edge of its influence.
    Eigen::Vector3d g = pull + std::pow(rq.influence, 3) * push;
    bool moved = false;
    if (g.norm() > 1e-12) {
      double len = std::min(rq.step, dist);
      for (int tries = 0; tries < 4 && !moved; ++tries, len *= 0.5) {
        const Eigen::Vector3d d = g.normalized() * len;
        PlaneConfig next{c.x + d.x(), c.z + d.y(), c.theta + d.z() / length};
        clampToGrid(next);
        if (free(next)) {
          c = next;
          moved = true;
        }
      }
    }
    if (moved) path.push_back(c);
    const double now = goalDistance(c, length);
    if (now < best - 0.5 * rq.step) {
      best = now;
      since_progress = 0;
    } else {
      ++since_progress;
    }
    if (since_progress < 40 && moved) continue;
    if (segmentFree(c, goal)) {
      path.push_back(goal);
      reached = true;
      break;
    }
    // A local minimum: a random walk (Barraquand and Latombe's randomized path planner).
    if (report.escapes >= rq.max_escapes) {
      report.trapped = true;
      report.trap = c;
      break;
    }
    ++report.escapes;
    const int walk = 20 + 10 * report.escapes;
    // The first escapes slide sideways in the plane, alternately to either side and farther
    // each time (an obstacle across the approach is passed beside it); then random walks.
    const bool sideways = report.escapes <= 6;
    const double side = report.escapes % 2 == 1 ? 1.0 : -1.0;
    for (int k = 0; k < walk; ++k) {
      PlaneConfig next = c;
      if (sideways) {
        next.x += side * rq.step;
      } else {
        const double a = angle(rng), b = angle(rng) * 0.5;
        next = {c.x + rq.step * std::cos(a) * std::cos(b),
                c.z + rq.step * std::sin(a) * std::cos(b),
                c.theta + rq.step * std::sin(b) / length};
      }
      clampToGrid(next);
      if (free(next)) {
        c = next;
        path.push_back(c);
      } else if (sideways) {
        break;
      }
    }
    best = goalDistance(c, length);
    since_progress = 0;
  }
  if (!reached) {
    report.stage.reason =
        report.trapped
            ? "trapped in a local minimum at x " + std::to_string(1000.0 * report.trap.x) +
                  " mm, z " + std::to_string(1000.0 * report.trap.z) + " mm, theta " +
                  std::to_string(report.trap.theta * 180.0 / kPi) + " deg after " +
                  std::to_string(report.escapes) + " random walks (nearest: the gripper's " +
                  blocking(report.trap) + ")"
            : "no path within " + std::to_string(rq.max_steps) + " steps";
    return finish();
  }

  // Shortcuts: straight stretches between path configurations where they are free.
  std::vector<PlaneConfig> smooth{path.front()};
  for (size_t i = 0; i + 1 < path.size();) {
    size_t j = path.size() - 1;
    const size_t stride = std::max<size_t>(1, (j - i) / 16);
    while (j > i + 1 && !segmentFree(path[i], path[j])) j = j > i + stride ? j - stride : i + 1;
    smooth.push_back(path[j]);
    i = j;
  }
  // Evenly spaced configurations along the shortened path, each checked.
  report.plane_path.push_back(smooth.front());
  for (size_t i = 1; i < smooth.size(); ++i) {
    const PlaneConfig& a = smooth[i - 1];
    const PlaneConfig& b = smooth[i];
    const double len = goalDistance({b.x - a.x, b.z - a.z, b.theta - a.theta}, length);
    const int n = std::max(1, static_cast<int>(std::ceil(len / rq.step)));
    for (int k = 1; k <= n; ++k) {
      const double t = static_cast<double>(k) / n;
      report.plane_path.push_back(
          {a.x + t * (b.x - a.x), a.z + t * (b.z - a.z), a.theta + t * (b.theta - a.theta)});
    }
  }
  report.min_clearance = std::numeric_limits<double>::infinity();
  for (const PlaneConfig& q : report.plane_path) {
    report.min_clearance = std::min(report.min_clearance, world.clearance(q).distance);
    Pose local = Pose::Identity();
    local.translation() = Eigen::Vector3d(q.x, 0.0, q.z);
    local.linear() = Eigen::AngleAxisd(q.theta, Eigen::Vector3d::UnitY()).toRotationMatrix();
    report.path.push_back(rq.grasp * local);
  }
  report.ok = true;
  return finish();
}

}  // namespace handey
