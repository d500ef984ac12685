#include "core/perception/cloud_segmentation.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <numeric>
#include <random>
#include <utility>

namespace handey {
namespace {

struct PlaneSums {
  double count = 0.0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  void add(const Eigen::Vector3d& p) {
    count += 1.0;
    sum += p;
    outer += p * p.transpose();
  }
  Eigen::Vector3d mean() const { return sum / count; }
  // Smallest principal axis and the fraction of variance along it (0 = flat).
  Eigen::Vector3d normal(double* curvature = nullptr) const {
    const Eigen::Vector3d m = mean();
    const Eigen::Matrix3d cov = outer / count - m * m.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    if (curvature) {
      const double total = eig.eigenvalues().sum();
      *curvature = total > 0.0 ? eig.eigenvalues()[0] / total : 1.0;
    }
    return eig.eigenvectors().col(0).normalized();
  }
};

int findRoot(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

SupportPlane findSupportPlane(const DepthMap& map, const PlaneFitOptions& options) {
  SupportPlane plane;
  const int w = map.width(), h = map.height();
  const int stride = std::max(1, options.sample_stride);
  std::vector<int> valid;
  std::vector<Eigen::Vector3d> world(static_cast<std::size_t>(w) * h, Eigen::Vector3d::Zero());
  std::vector<int> samples;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (!map.valid(u, v)) continue;
      const int i = v * w + u;
      world[i] = map.pointWorld(u, v);
      valid.push_back(i);
      if (u % stride == 0 && v % stride == 0) samples.push_back(i);
    }
  }
  if (samples.size() < 3) return plane;
  std::mt19937_64 rng(options.seed);
  const double tol = options.inlier_distance;
  std::size_t best_count = 0;
  Eigen::Vector3d best_normal = Eigen::Vector3d::UnitZ();
  double best_offset = 0.0;
  for (int it = 0; it < options.iterations; ++it) {
    const Eigen::Vector3d& a = world[samples[rng() % samples.size()]];
    const Eigen::Vector3d& b = world[samples[rng() % samples.size()]];
    const Eigen::Vector3d& c = world[samples[rng() % samples.size()]];
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    if (cross.norm() < 1e-9) continue;
    const Eigen::Vector3d normal = cross.normalized();
    const double offset = normal.dot(a);
    std::size_t count = 0;
    for (int i : samples) {
      if (std::abs(normal.dot(world[i]) - offset) <= tol) ++count;
    }
    if (count > best_count) best_count = count, best_normal = normal, best_offset = offset;
  }
  if (best_count < 3) return plane;
  // Least-squares refits on all pixels within the band.
  for (int round = 0; round < 4; ++round) {
    PlaneSums sums;
    plane.inliers.clear();
    for (int i : valid) {
      if (std::abs(best_normal.dot(world[i]) - best_offset) <= tol) {
        plane.inliers.push_back(i);
        sums.add(world[i]);
      }
    }
    if (sums.count < 3) return plane;
    best_normal = sums.normal();
    best_offset = best_normal.dot(sums.mean());
  }
  if (best_normal.dot(map.camera().pose.translation()) - best_offset < 0.0) {
    best_normal = -best_normal, best_offset = -best_offset;
  }
  plane.normal = best_normal;
  plane.offset = best_offset;
  plane.inliers.clear();
  double sq = 0.0;
  for (int i : valid) {
    const double d = plane.height(world[i]);
    if (std::abs(d) <= tol) plane.inliers.push_back(i), sq += d * d;
  }
  plane.found = !plane.inliers.empty();
  plane.rms = plane.found ? std::sqrt(sq / static_cast<double>(plane.inliers.size())) : 0.0;
  return plane;
}

Segmentation segmentObjects(const DepthMap& map, const SupportPlane& plane,
                            const SegmentationOptions& o) {
  const int w = map.width(), h = map.height();
  const std::size_t n = static_cast<std::size_t>(w) * h;
  Segmentation out;
  out.label.assign(n, -1);
  if (!plane.found) return out;

  // Object pixels and their points in the optical frame (depth jumps are judged along z).
  std::vector<char> mask(n, 0);
  std::vector<Eigen::Vector3d> pc(n, Eigen::Vector3d::Zero());
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (!map.valid(u, v)) continue;
      const int i = v * w + u;
      pc[i] = map.pointCamera(u, v);
      if (plane.height(map.camera().pose * pc[i]) > o.min_height) mask[i] = 1;
    }
  }
  auto continuous = [&](int a, int b) {
    return std::abs(pc[a].z() - pc[b].z()) < o.jump_fraction * std::min(pc[a].z(), pc[b].z());
  };

  // Pixel normals (towards the sensor) and curvature from the continuous part of a window.
  std::vector<Eigen::Vector3d> normal(n, Eigen::Vector3d::Zero());
  std::vector<double> curvature(n, 1.0);
  const int r = std::max(1, o.normal_radius);
  const double fx = map.camera().fx;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const int i = v * w + u;
      if (!mask[i]) continue;
      const double reach = 3.0 * r * pc[i].z() / fx;
      PlaneSums sums;
      for (int dv = -r; dv <= r; ++dv) {
        const int vv = v + dv;
        if (vv < 0 || vv >= h) continue;
        for (int du = -r; du <= r; ++du) {
          const int uu = u + du;
          if (uu < 0 || uu >= w) continue;
          const int j = vv * w + uu;
          if (mask[j] && (pc[j] - pc[i]).norm() < reach) sums.add(pc[j]);
        }
      }
      if (sums.count < 5) continue;
      Eigen::Vector3d nrm = sums.normal(&curvature[i]);
      if (nrm.dot(pc[i]) > 0.0) nrm = -nrm;
      normal[i] = nrm;
    }
  }

  // Planar patches grown from the flattest pixels first.
  std::vector<int> order;
  for (std::size_t i = 0; i < n; ++i) {
    if (mask[i] && normal[i].squaredNorm() > 0.5) order.push_back(static_cast<int>(i));
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return curvature[a] < curvature[b]; });
  std::vector<int> patch(n, -1);
  std::vector<PlaneSums> patch_sums;
  const double cos_patch = std::cos(o.patch_angle);
  const int du4[4] = {1, -1, 0, 0}, dv4[4] = {0, 0, 1, -1};
  std::vector<int> members;
  for (int seed : order) {
    if (patch[seed] != -1) continue;
    const int id = static_cast<int>(patch_sums.size());
    PlaneSums sums;
    Eigen::Vector3d pn = normal[seed];
    Eigen::Vector3d pm = pc[seed];
    double next_refit = 8.0;
    members.clear();
    std::deque<int> queue{seed};
    patch[seed] = id;
    while (!queue.empty()) {
      const int p = queue.front();
      queue.pop_front();
      members.push_back(p);
      sums.add(pc[p]);
      if (sums.count >= next_refit) {
        pn = sums.normal();
        if (pn.dot(normal[seed]) < 0.0) pn = -pn;
        pm = sums.mean();
        next_refit *= 1.5;
      }
      const int pu = p % w, pv = p / w;
      for (int k = 0; k < 4; ++k) {
        const int qu = pu + du4[k], qv = pv + dv4[k];
        if (qu < 0 || qu >= w || qv < 0 || qv >= h) continue;
        const int q = qv * w + qu;
        if (!mask[q] || patch[q] != -1 || normal[q].squaredNorm() < 0.5) continue;
        if (!continuous(p, q)) continue;
        const double z = pc[q].z();
        const double tol = o.patch_tolerance + o.patch_tolerance_z2 * z * z;
        if (std::abs(pn.dot(pc[q] - pm)) > tol || normal[q].dot(pn) < cos_patch) continue;
        patch[q] = id;
        queue.push_back(q);
      }
    }
    if (static_cast<int>(members.size()) < o.min_patch_pixels) {
      for (int p : members) patch[p] = -2;  // leftover, attached below
      continue;
    }
    patch_sums.push_back(sums);
  }
  // Grows patches over the pixels no patch holds yet, each joining the patch of the pixel
  // that reaches it (breadth first, so the nearest).
  auto flood = [&](std::deque<int> queue) {
    while (!queue.empty()) {
      const int p = queue.front();
      queue.pop_front();
      const int pu = p % w, pv = p / w;
      for (int k = 0; k < 4; ++k) {
        const int qu = pu + du4[k], qv = pv + dv4[k];
        if (qu < 0 || qu >= w || qv < 0 || qv >= h) continue;
        const int q = qv * w + qu;
        if (!mask[q] || patch[q] >= 0 || !continuous(p, q)) continue;
        patch[q] = patch[p];
        patch_sums[patch[p]].add(pc[q]);
        queue.push_back(q);
      }
    }
  };
  // Leftovers (creases, noisy bits) join the patch that reaches them first.
  {
    std::deque<int> queue;
    for (std::size_t i = 0; i < n; ++i) {
      if (patch[i] >= 0) queue.push_back(static_cast<int>(i));
    }
    flood(std::move(queue));
  }
  // Leftovers no patch reaches (a small curved object) become patches of their own.
  for (std::size_t s = 0; s < n; ++s) {
    if (!mask[s] || patch[s] >= 0) continue;
    patch[s] = static_cast<int>(patch_sums.size());
    patch_sums.emplace_back();
    patch_sums.back().add(pc[s]);
    flood(std::deque<int>{static_cast<int>(s)});
  }
  const int np = static_cast<int>(patch_sums.size());
  out.patches = np;
  std::vector<Eigen::Vector3d> pnorm(np), pmean(np);
  for (int a = 0; a < np; ++a) {
    pnorm[a] = patch_sums[a].normal();
    pmean[a] = patch_sums[a].mean();
    if (pnorm[a].dot(pmean[a]) > 0.0) pnorm[a] = -pnorm[a];
  }

  // Adjacency across continuous pixel pairs, with the pixel normals a little way off the
  // boundary on either side (beyond the normal window, so a crease is not blurred away).
  struct Contact {
    int count = 0;
    int normal_samples = 0;
    double normal_dot = 0.0;
    double step = 0.0;  // summed distance of b's sample point from a's tangent plane
  };
  std::map<std::pair<int, int>, Contact> contacts;
  const int off = r + 1;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const int p = v * w + u;
      if (patch[p] < 0) continue;
      for (int k = 0; k < 4; k += 2) {  // right and down
        const int qu = u + du4[k], qv = v + dv4[k];
        if (qu >= w || qv >= h) continue;
        const int q = qv * w + qu;
        if (patch[q] < 0 || patch[q] == patch[p] || !continuous(p, q)) continue;
        const int a = patch[p], b = patch[q];
        Contact& c = contacts[{std::min(a, b), std::max(a, b)}];
        ++c.count;
        const int au = u - du4[k] * off, av = v - dv4[k] * off;
        const int bu = qu + du4[k] * off, bv = qv + dv4[k] * off;
        if (au >= 0 && av >= 0 && bu < w && bv < h) {
          const int ia = av * w + au, ib = bv * w + bu;
          if (patch[ia] == a && patch[ib] == b && normal[ia].squaredNorm() > 0.5 &&
              normal[ib].squaredNorm() > 0.5) {
            ++c.normal_samples;
            c.normal_dot += normal[ia].dot(normal[ib]);
            c.step += std::abs(normal[ia].dot(pc[ib] - pc[ia]));
          }
        }
      }
    }
  }
  std::vector<int> parent(np);
  std::iota(parent.begin(), parent.end(), 0);
  const double cos_smooth = std::cos(o.smooth_angle);
  for (const auto& [key, c] : contacts) {
    if (c.count < o.min_contact_pixels) continue;
    const int a = key.first, b = key.second;
    // LCCP's criterion on the two patch planes through their centroids: convex when each
    // centroid lies behind the other's plane. (Measured at points near the common boundary
    // instead, it proved less reliable on the mOSD captures: crease pixels are noisy.)
    const Eigen::Vector3d d = (pmean[a] - pmean[b]).normalized();
    const double convexity = (pnorm[a] - pnorm[b]).dot(d);
    const bool convex = convexity > -o.convex_tolerance;
    // Smooth: the normals agree across the boundary and the surface does not step (two
    // parallel faces a little apart are not one surface).
    const bool smooth = c.normal_samples > 0 && c.normal_dot / c.normal_samples > cos_smooth &&
                        c.step / c.normal_samples < o.smooth_step;
    if (convex || smooth) parent[findRoot(parent, a)] = findRoot(parent, b);
  }

  // Objects: merged patches, large enough, largest first.
  std::map<int, std::vector<int>> groups;
  for (std::size_t i = 0; i < n; ++i) {
    if (patch[i] >= 0) groups[findRoot(parent, patch[i])].push_back(static_cast<int>(i));
  }
  std::vector<std::vector<int>> kept;
  for (auto& [root, pixels] : groups) {
    if (static_cast<int>(pixels.size()) >= o.min_object_pixels) kept.push_back(std::move(pixels));
  }
  std::stable_sort(kept.begin(), kept.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  for (auto& pixels : kept) {
    SegmentedObject obj;
    std::vector<Eigen::Vector3d> points;
    points.reserve(pixels.size());
    for (int i : pixels) points.push_back(map.camera().pose * pc[i]);
    obj.box_min = obj.box_max = points.front();
    for (const auto& p : points) {
      obj.box_min = obj.box_min.cwiseMin(p);
      obj.box_max = obj.box_max.cwiseMax(p);
    }
    BoxFitOptions box_options = o.box;
    box_options.viewpoint = map.camera().pose.translation();
    obj.box = fitBox(points, box_options);
    obj.box_like = obj.box.ok && obj.box.explained_fraction >= o.box_min_explained;
    const int index = static_cast<int>(out.objects.size());
    for (int i : pixels) out.label[i] = index;
    obj.pixels = std::move(pixels);
    out.objects.push_back(std::move(obj));
  }
  return out;
}

DepthMap organizePoints(const std::vector<Eigen::Vector3d>& points, const CameraModel& camera,
                        std::vector<int>* pixel_of_point) {
  DepthMap map(camera);
  const Pose to_camera = camera.pose.inverse();
  if (pixel_of_point) pixel_of_point->assign(points.size(), -1);
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector3d p = to_camera * points[k];
    if (!p.allFinite() || !(p.z() > 0.0)) continue;
    const Eigen::Vector2d uv = camera.project(p);
    const long u = std::lround(uv.x()), v = std::lround(uv.y());
    if (u < 0 || u >= camera.width || v < 0 || v >= camera.height) continue;
    float& depth = map.at(static_cast<int>(u), static_cast<int>(v));
    if (depth == 0.0f || p.z() < depth) depth = static_cast<float>(p.z());
    if (pixel_of_point) (*pixel_of_point)[k] = static_cast<int>(v * camera.width + u);
  }
  return map;
}

}  // namespace handey
