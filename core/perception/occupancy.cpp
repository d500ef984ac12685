#include "core/perception/occupancy.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/perception/range_finder_sim.hpp"

namespace handey {
namespace {

// A located part's depth alone, in the window of the image where it can appear.
struct PartView {
  DepthMap depth;
  int u0 = 0, v0 = 0;
};

// Voxels over a box of the world, one byte each.
class VoxelGrid {
 public:
  VoxelGrid(const Eigen::Vector3d& origin, double cell, const Eigen::Vector3i& size)
      : origin_(origin),
        cell_(cell),
        size_(size),
        cells_(static_cast<size_t>(size.x()) * size.y() * size.z(), 0) {}

  const Eigen::Vector3i& size() const { return size_; }
  double cell() const { return cell_; }
  const Eigen::Vector3d& origin() const { return origin_; }
  size_t index(int i, int j, int k) const {
    return (static_cast<size_t>(k) * size_.y() + j) * size_.x() + i;
  }
  uint8_t& at(int i, int j, int k) { return cells_[index(i, j, k)]; }
  uint8_t at(int i, int j, int k) const { return cells_[index(i, j, k)]; }

  bool cellOf(const Eigen::Vector3d& p, Eigen::Vector3i& c) const {
    const Eigen::Vector3d f = (p - origin_) / cell_;
    for (int a = 0; a < 3; ++a) {
      if (!(f[a] >= 0.0 && f[a] < size_[a])) return false;
      c[a] = static_cast<int>(f[a]);
    }
    return true;
  }
  // Every voxel the segment passes through (sampled at a quarter cell).
  void markSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, uint8_t value) {
    const double length = (b - a).norm();
    const int steps = std::max(1, static_cast<int>(std::ceil(length / (0.25 * cell_))));
    Eigen::Vector3i c;
    for (int s = 0; s <= steps; ++s) {
      const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(s) / steps);
      if (cellOf(p, c)) {
        uint8_t& v = at(c.x(), c.y(), c.z());
        v = std::max(v, value);
      }
    }
  }

 private:
  Eigen::Vector3d origin_;
  double cell_;
  Eigen::Vector3i size_;
  std::vector<uint8_t> cells_;
};

// The depths (along the optical axis) between which the ray of pixel (u, v) is inside the
// box, or false when it misses it.
bool rayThroughBox(const CameraModel& camera, double u, double v, const AxisBox& box, double& z0,
                   double& z1) {
  const Eigen::Vector3d origin = camera.pose.translation();
  const Eigen::Vector3d dir = camera.pose.linear() * camera.unproject(u, v, 1.0);  // per unit z
  double lo = 0.0, hi = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) < 1e-12) {
      if (origin[a] < box.min[a] || origin[a] > box.max[a]) return false;
      continue;
    }
    double t0 = (box.min[a] - origin[a]) / dir[a];
    double t1 = (box.max[a] - origin[a]) / dir[a];
    if (t0 > t1) std::swap(t0, t1);
    lo = std::max(lo, t0);
    hi = std::min(hi, t1);
  }
  if (!(hi > lo)) return false;
  z0 = lo;
  z1 = hi;
  return true;
}

}  // namespace

double occupancyTolerance(double noise_sigma) { return std::max(0.004, 4.0 * noise_sigma); }

std::string occupancyPolicy(const OccupancyOptions& o, double tolerance) {
  std::ostringstream out;
  out << "returns no modelled body explains (more than " << shortMillimetres(tolerance)
      << " in front of the modelled surface on their ray, farther than "
      << shortMillimetres(o.part_tolerance) << " from a located part, with at least "
      << o.min_support
      << " such neighbours) are clutter, and the space behind each along the sensor's ray, down "
         "to the first modelled surface, is occupied; a ray without return in a gap of up to "
      << o.gap_radius
      << " pixels between returns is occupied from the nearest clutter return around it down; "
         "inside the V-area a ray with no return that near, and the space outside the image, are "
         "occupied; space hidden only by a located part or a modelled body is not; voxels of "
      << shortMillimetres(o.cell) << ", boxes grown by " << shortMillimetres(o.padding);
  return out.str();
}

SensedOccupancy buildOccupancy(const DepthMap& map, const Scene& believed,
                               const OccupancyOptions& o) {
  HANDEY_THROW_UNLESS(std::isfinite(o.cell) && o.cell >= 0.001 && o.cell <= 0.1, "",
                      "occupancy.cell", "must be between 1 mm and 10 cm");
  HANDEY_THROW_UNLESS(std::isfinite(o.padding) && o.padding >= 0.0 && o.padding <= 0.1, "",
                      "occupancy.padding", "must be between 0 and 10 cm");
  HANDEY_THROW_UNLESS(std::isfinite(o.part_tolerance) && o.part_tolerance >= 0.0, "",
                      "occupancy.part_tolerance", "must not be negative");
  HANDEY_THROW_UNLESS(std::isfinite(o.noise_sigma) && o.noise_sigma >= 0.0, "",
                      "occupancy.noise_sigma", "must not be negative");
  HANDEY_THROW_UNLESS(!std::isnan(o.tolerance), "", "occupancy.tolerance", "is not a number");
  HANDEY_THROW_UNLESS(o.min_support >= 0 && o.min_support <= 8, "", "occupancy.min_support",
                      "must be 0 to 8");
  HANDEY_THROW_UNLESS(o.fill_radius >= 0 && o.fill_radius <= 8, "", "occupancy.fill_radius",
                      "must be 0 to 8");
  HANDEY_THROW_UNLESS(o.gap_radius >= 0 && o.gap_radius <= 32, "", "occupancy.gap_radius",
                      "must be 0 to 32");
  const double tolerance = o.tolerance >= 0.0 ? o.tolerance : occupancyTolerance(o.noise_sigma);

  SensedOccupancy out;
  out.cell = o.cell;
  out.padding = o.padding;
  out.source = o.source;
  out.policy = occupancyPolicy(o, tolerance);

  const AxisBox& va = believed.v_area;
  const Eigen::Vector3d va_size = va.size();
  if (!(va_size.x() > 0.0 && va_size.y() > 0.0 && va_size.z() > 0.0) || !va_size.allFinite()) {
    out.note =
        "the V-area is empty: no occupancy model, the clutter the range finder saw is "
        "not avoided";
    return out;
  }
  const CameraModel& camera = map.camera();
  const int width = map.width(), height = map.height();
  if (width <= 0 || height <= 0 || map.data().size() != static_cast<size_t>(width) * height) {
    out.note = "no depth map: no occupancy model, the clutter is not avoided";
    return out;
  }
  const double floor_z = va.min.z();

  // What the modelled world predicts on every ray, and each located part alone.
  std::vector<SimMesh> known;
  for (const Body& b : believed.bodies()) {
    if (b.role == BodyRole::Clutter || !b.geometry) continue;
    known.push_back({b.geometry, b.pose, false});
  }
  RangeSimOptions exact;
  exact.noise_sigma = 0.0;
  exact.grazing_limit = 0.5 * M_PI;
  DepthMap predicted(camera);
  if (!known.empty()) predicted = RangeFinderSim(known, 0.0).render(camera, exact);
  std::vector<PartView> parts;
  for (const std::string& name : o.located) {
    const Body& b = believed.body(name);  // throws for an unknown body
    HANDEY_THROW_UNLESS(b.geometry != nullptr, believed.source, "bodies." + name,
                        "a located part without geometry");
    const std::vector<SimMesh> alone{{b.geometry, b.pose, false}};
    const CameraModel crop = cropToSolids(camera, alone);
    PartView view;
    view.depth = RangeFinderSim(alone, 0.0).render(crop, exact);
    view.u0 = static_cast<int>(std::lround(camera.cx - crop.cx));
    view.v0 = static_cast<int>(std::lround(camera.cy - crop.cy));
    parts.push_back(std::move(view));
  }

  // A pixel without return is no evidence where a pixel within fill_radius has one (a single
  // dropout, a rim seen edge-on); one in a wider gap between returns (the side of a box seen
  // edge-on, which gives none) is occupied only from the nearest return within gap_radius
  // down, as if that return were its own; only a pixel with none that near is unseen.
  const std::vector<float>& depth = map.data();
  std::vector<uint8_t> isolated(depth.size(), 0);  // 1: unseen, 2: in a gap
  std::vector<float> gap_depth(depth.size(), 0.0f);
  {
    const int r = o.fill_radius, g = std::max(o.gap_radius, o.fill_radius);
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        if (depth[static_cast<size_t>(v) * width + u] > 0.0f) continue;
        bool near = false;
        float nearest = 0.0f;
        for (int dv = -g; dv <= g && !near; ++dv) {
          for (int du = -g; du <= g; ++du) {
            const int uu = u + du, vv = v + dv;
            if (uu < 0 || vv < 0 || uu >= width || vv >= height) continue;
            const float d = depth[static_cast<size_t>(vv) * width + uu];
            if (d <= 0.0f) continue;
            if (std::abs(du) <= r && std::abs(dv) <= r) {
              near = true;
              break;
            }
            if (nearest == 0.0f || d < nearest) nearest = d;
          }
        }
        const size_t i = static_cast<size_t>(v) * width + u;
        if (near) continue;
        isolated[i] = nearest > 0.0f ? 2 : 1;
      }
    }
  }

  const Pose& to_world = camera.pose;
  const auto worldPoint = [&](double u, double v, double z) {
    return Eigen::Vector3d(to_world * camera.unproject(u, v, z));
  };
  const auto nearLocatedPart = [&](int u, int v, const Eigen::Vector3d& x, double z) {
    const int w = std::max(1, static_cast<int>(std::ceil(o.part_tolerance * camera.fx / z)));
    const double tol2 = o.part_tolerance * o.part_tolerance;
    for (const PartView& p : parts) {
      const int cu = u - p.u0, cv = v - p.v0;
      if (cu < -w || cv < -w || cu >= p.depth.width() + w || cv >= p.depth.height() + w) continue;
      for (int dv = -w; dv <= w; ++dv) {
        for (int du = -w; du <= w; ++du) {
          const int pu = cu + du, pv = cv + dv;
          if (pu < 0 || pv < 0 || pu >= p.depth.width() || pv >= p.depth.height()) continue;
          const float d = p.depth.at(pu, pv);
          if (d <= 0.0f) continue;
          if ((worldPoint(u + du, v + dv, d) - x).squaredNorm() <= tol2) return true;
        }
      }
    }
    return false;
  };

  // 1 = clutter return, 2 = unseen ray.
  enum : uint8_t { kNone = 0, kClutter = 1, kUnseen = 2, kGap = 3 };
  std::vector<uint8_t> label(static_cast<size_t>(width) * height, kNone);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const size_t i = static_cast<size_t>(v) * width + u;
      float m = depth[i];
      if (m <= 0.0f) {
        if (isolated[i] == 1) {
          label[i] = kUnseen;
          continue;
        }
        continue;  // in a gap: decided below, from the clutter around it
      }
      const float p = predicted.data()[i];
      if (p > 0.0f && m > p - tolerance) continue;
      const Eigen::Vector3d x = worldPoint(u, v, m);
      if (x.z() < floor_z + tolerance) continue;  // the table's level: nothing stands there
      if (!parts.empty() && nearLocatedPart(u, v, x, m)) continue;
      label[i] = kClutter;
    }
  }
  // A clutter return without enough clutter around it is noise.
  if (o.min_support > 0) {
    std::vector<uint8_t> kept(label);
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const size_t i = static_cast<size_t>(v) * width + u;
        if (label[i] != kClutter) continue;
        int support = 0;
        for (int dv = -1; dv <= 1; ++dv) {
          for (int du = -1; du <= 1; ++du) {
            if (du == 0 && dv == 0) continue;
            const int uu = u + du, vv = v + dv;
            if (uu < 0 || vv < 0 || uu >= width || vv >= height) continue;
            support += label[static_cast<size_t>(vv) * width + uu] == kClutter;
          }
        }
        if (support < o.min_support) kept[i] = kNone;
      }
    }
    label.swap(kept);
  }
  // A pixel in a gap between returns takes the nearest clutter return around it (the edge-on
  // side of a clutter box): occupied from there down. Beside modelled bodies only, it is no
  // evidence (a modelled face seen edge-on).
  if (o.gap_radius > 0) {
    const int g = o.gap_radius;
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const size_t i = static_cast<size_t>(v) * width + u;
        if (isolated[i] != 2) continue;
        float nearest = 0.0f;
        for (int dv = -g; dv <= g; ++dv) {
          for (int du = -g; du <= g; ++du) {
            const int uu = u + du, vv = v + dv;
            if (uu < 0 || vv < 0 || uu >= width || vv >= height) continue;
            const size_t j = static_cast<size_t>(vv) * width + uu;
            if (label[j] != kClutter) continue;
            if (nearest == 0.0f || depth[j] < nearest) nearest = depth[j];
          }
        }
        if (nearest <= 0.0f) continue;
        gap_depth[i] = nearest;
        label[i] = kGap;
      }
    }
  }

  // The occupied segments of the rays, in the world.
  struct Segment {
    Eigen::Vector3d a, b;
    uint8_t kind;
  };
  std::vector<Segment> segments;
  const double z_cap = floor_z + 1.0;  // nothing is modelled higher than a metre above the table
  const AxisBox below_cap{Eigen::Vector3d(-1e9, -1e9, floor_z), Eigen::Vector3d(1e9, 1e9, z_cap)};
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const size_t i = static_cast<size_t>(v) * width + u;
      if (label[i] == kNone) continue;
      const float p = predicted.data()[i];
      double z0 = 0.0, z1 = 0.0;
      if (label[i] == kClutter || label[i] == kGap) {
        const bool gap = label[i] == kGap;
        out.clutter_pixels += gap ? 0 : 1;
        if (!rayThroughBox(camera, u, v, below_cap, z0, z1)) continue;
        z0 = std::max(z0, static_cast<double>(gap ? gap_depth[i] : depth[i]));
      } else {
        if (!rayThroughBox(camera, u, v, va, z0, z1)) continue;
      }
      if (p > 0.0f) z1 = std::min(z1, static_cast<double>(p));
      if (!(z1 > z0)) continue;
      segments.push_back({worldPoint(u, v, z0), worldPoint(u, v, z1),
                          label[i] == kGap ? static_cast<uint8_t>(kClutter) : label[i]});
    }
  }

  // The grid: the V-area and every segment.
  Eigen::AlignedBox3d bounds(va.min, va.max);
  for (const Segment& s : segments) {
    bounds.extend(s.a);
    bounds.extend(s.b);
  }
  const Eigen::Vector3d origin(bounds.min().x(), bounds.min().y(), floor_z);
  Eigen::Vector3i size;
  for (int a = 0; a < 3; ++a) {
    const double extent = (a == 2 ? bounds.max().z() - floor_z : bounds.sizes()[a]);
    size[a] = std::clamp(static_cast<int>(std::ceil(extent / o.cell)) + 1, 1, 1200);
  }
  VoxelGrid grid(origin, o.cell, size);
  for (const Segment& s : segments) grid.markSegment(s.a, s.b, s.kind);

  // The V-area beyond the image: unseen.
  const Pose to_camera = camera.pose.inverse();
  const auto seen = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d c = to_camera * p;
    if (!(c.z() > 1e-6)) return false;
    const Eigen::Vector2d uv = camera.project(c);
    return uv.x() >= -0.5 && uv.y() >= -0.5 && uv.x() <= width - 0.5 && uv.y() <= height - 0.5;
  };
  const int k_top =
      std::min(size.z() - 1, static_cast<int>(std::floor((va.max.z() - floor_z) / o.cell)));
  for (int j = 0; j < size.y(); ++j) {
    for (int i = 0; i < size.x(); ++i) {
      const Eigen::Vector3d c = origin + o.cell * Eigen::Vector3d(i + 0.5, j + 0.5, 0.0);
      if (c.x() < va.min.x() || c.x() > va.max.x() || c.y() < va.min.y() || c.y() > va.max.y())
        continue;
      const Eigen::Vector3d lo(c.x(), c.y(), floor_z), hi(c.x(), c.y(), va.max.z());
      if (seen(lo) && seen(hi)) continue;
      for (int k = 0; k <= k_top; ++k) grid.at(i, j, k) = kUnseen;
    }
  }
  for (int j = 0; j < size.y(); ++j) {
    for (int i = 0; i < size.x(); ++i) {
      for (int k = 0; k < size.z(); ++k) {
        if (grid.at(i, j, k) == kUnseen) {
          ++out.unseen_columns;
          break;
        }
      }
    }
  }

  // Greedy merge: each box grown along x, then y, then z while every voxel is occupied and
  // not yet taken.
  std::vector<uint8_t> taken(static_cast<size_t>(size.x()) * size.y() * size.z(), 0);
  const auto free = [&](int i, int j, int k) {
    return grid.at(i, j, k) == kNone || taken[grid.index(i, j, k)] != 0;
  };
  for (int k = 0; k < size.z(); ++k) {
    for (int j = 0; j < size.y(); ++j) {
      for (int i = 0; i < size.x(); ++i) {
        if (free(i, j, k)) continue;
        int i1 = i;
        while (i1 + 1 < size.x() && !free(i1 + 1, j, k)) ++i1;
        int j1 = j;
        const auto rowFree = [&](int jj, int kk) {
          for (int ii = i; ii <= i1; ++ii) {
            if (free(ii, jj, kk)) return true;
          }
          return false;
        };
        while (j1 + 1 < size.y() && !rowFree(j1 + 1, k)) ++j1;
        int k1 = k;
        const auto layerFree = [&](int kk) {
          for (int jj = j; jj <= j1; ++jj) {
            if (rowFree(jj, kk)) return true;
          }
          return false;
        };
        while (k1 + 1 < size.z() && !layerFree(k1 + 1)) ++k1;
        for (int kk = k; kk <= k1; ++kk) {
          for (int jj = j; jj <= j1; ++jj) {
            for (int ii = i; ii <= i1; ++ii) taken[grid.index(ii, jj, kk)] = 1;
          }
        }
        Eigen::Vector3d lo = origin + o.cell * Eigen::Vector3d(i, j, k);
        Eigen::Vector3d hi = origin + o.cell * Eigen::Vector3d(i1 + 1, j1 + 1, k1 + 1);
        lo -= Eigen::Vector3d::Constant(o.padding);
        hi += Eigen::Vector3d::Constant(o.padding);
        lo.z() = std::max(lo.z(), floor_z);
        out.boxes.push_back(SensedOccupancy::box(lo, hi));
      }
    }
  }
  if (map.validCount() == 0) {
    out.note = "the depth map has no return: the V-area is taken as occupied";
  }
  return out;
}

SensedOccupancy senseOccupancy(const Scene& scene, std::uint64_t seed,
                               const std::vector<std::string>& located, const DepthMap* map) {
  OccupancyOptions options;
  options.noise_sigma = scene.range_finder.noise_sigma;
  options.located = located;
  if (map != nullptr) {
    options.source = "the given depth map";
    return buildOccupancy(*map, scene, options);
  }
  RangeSimOptions sim;
  sim.seed = seed;
  options.source = "the simulated range finder (seed " + std::to_string(seed) + ")";
  return buildOccupancy(renderDepth(scene, CameraModel::fromRangeFinder(scene.range_finder), sim),
                        scene, options);
}

}  // namespace handey
