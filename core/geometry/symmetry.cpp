#include "core/geometry/symmetry.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace handey {
namespace {

struct Corner {
  Eigen::Vector3d point;
  Eigen::Vector3d dir_a;  // unit directions of two non-parallel edges leaving the corner
  Eigen::Vector3d dir_b;
  double length_a, length_b, dihedral_a, dihedral_b;
};

// Each (edge, other edge at the same end, both non-parallel) gives a frame that pins a motion.
std::vector<Corner> corners(const Polyhedron& model, double tol) {
  std::vector<Corner> out;
  const auto& edges = model.edges();
  for (size_t i = 0; i < edges.size(); ++i) {
    for (int end_i = 0; end_i < 2; ++end_i) {
      const Eigen::Vector3d p = end_i == 0 ? edges[i].p0 : edges[i].p1;
      const Eigen::Vector3d q = end_i == 0 ? edges[i].p1 : edges[i].p0;
      for (size_t j = 0; j < edges.size(); ++j) {
        if (j == i) continue;
        for (int end_j = 0; end_j < 2; ++end_j) {
          const Eigen::Vector3d r = end_j == 0 ? edges[j].p0 : edges[j].p1;
          const Eigen::Vector3d s = end_j == 0 ? edges[j].p1 : edges[j].p0;
          if ((r - p).norm() > tol) continue;
          const Eigen::Vector3d da = (q - p).normalized(), db = (s - r).normalized();
          if (da.cross(db).norm() < 1e-3) continue;
          out.push_back({p, da, db, edges[i].length(), edges[j].length(), edges[i].dihedral,
                         edges[j].dihedral});
        }
      }
    }
  }
  return out;
}

Eigen::Matrix3d frameOf(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d x = a.normalized();
  const Eigen::Vector3d z = a.cross(b).normalized();
  Eigen::Matrix3d m;
  m.col(0) = x;
  m.col(1) = z.cross(x);
  m.col(2) = z;
  return m;
}

}  // namespace

std::vector<Pose> symmetryTransforms(const Polyhedron& model, double relative_tolerance) {
  std::vector<Pose> result{Pose::Identity()};
  const double diag = model.bounds().diagonal().norm();
  if (model.edges().empty() || !(diag > 0.0)) return result;
  const double tol = std::max(relative_tolerance * diag, 1e-12);
  const std::vector<Corner> all = corners(model, tol);
  if (all.empty()) return result;
  const Corner& ref = all.front();
  const Eigen::Matrix3d ref_frame = frameOf(ref.dir_a, ref.dir_b);
  const double angle_ref = std::acos(std::clamp(ref.dir_a.dot(ref.dir_b), -1.0, 1.0));

  const auto& edges = model.edges();
  auto edgeMapped = [&](const Pose& t, const Edge& e) {
    const Eigen::Vector3d a = t * e.p0, b = t * e.p1;
    for (const Edge& f : edges) {
      if (std::abs(f.dihedral - e.dihedral) > 1e-4) continue;
      if (((f.p0 - a).norm() < tol && (f.p1 - b).norm() < tol) ||
          ((f.p0 - b).norm() < tol && (f.p1 - a).norm() < tol))
        return true;
    }
    return false;
  };

  for (const Corner& c : all) {
    if (std::abs(c.length_a - ref.length_a) > tol || std::abs(c.length_b - ref.length_b) > tol)
      continue;
    if (std::abs(c.dihedral_a - ref.dihedral_a) > 1e-4 ||
        std::abs(c.dihedral_b - ref.dihedral_b) > 1e-4)
      continue;
    const double angle = std::acos(std::clamp(c.dir_a.dot(c.dir_b), -1.0, 1.0));
    if (std::abs(angle - angle_ref) > 1e-4) continue;
    Pose t = Pose::Identity();
    t.linear() = frameOf(c.dir_a, c.dir_b) * ref_frame.transpose();
    t.translation() = c.point - t.linear() * ref.point;
    if (t.isApprox(Pose::Identity(), 1e-9)) continue;
    if ((t * model.centerOfMass() - model.centerOfMass()).norm() > 10 * tol) continue;
    bool ok = true;
    for (const Edge& e : edges) {
      if (!edgeMapped(t, e)) {
        ok = false;
        break;
      }
    }
    if (!ok) continue;
    const bool duplicate = std::any_of(result.begin(), result.end(), [&](const Pose& p) {
      return (p.linear() - t.linear()).norm() < 1e-6 &&
             (p.translation() - t.translation()).norm() < tol;
    });
    if (!duplicate) result.push_back(t);
  }
  std::sort(result.begin() + 1, result.end(), [](const Pose& a, const Pose& b) {
    const Eigen::AngleAxisd aa(a.linear()), bb(b.linear());
    if (std::abs(aa.angle() - bb.angle()) > 1e-9) return aa.angle() < bb.angle();
    const Eigen::Vector3d x = aa.axis(), y = bb.axis();
    return std::lexicographical_compare(x.data(), x.data() + 3, y.data(), y.data() + 3);
  });
  return result;
}

namespace {

// Points about `spacing` apart on every triangle of the model (its corners and edges included).
std::vector<Eigen::Vector3d> surfaceSamples(const Polyhedron& model, double spacing) {
  std::vector<Eigen::Vector3d> out = model.vertices();
  const auto& v = model.vertices();
  for (const Eigen::Vector3i& t : model.triangles()) {
    const Eigen::Vector3d &a = v[t[0]], &b = v[t[1]], &c = v[t[2]];
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const int n = std::clamp(static_cast<int>(std::ceil(longest / spacing)), 1, 200);
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; i + j <= n; ++j) {
        const double s = static_cast<double>(i) / n, r = static_cast<double>(j) / n;
        out.push_back(a + s * (b - a) + r * (c - a));
      }
    }
  }
  return out;
}

double oneSided(const std::vector<Eigen::Vector3d>& points, const Pose& motion,
                const Polyhedron& model) {
  const auto& v = model.vertices();
  double worst = 0.0;
  for (const Eigen::Vector3d& p0 : points) {
    const Eigen::Vector3d p = motion * p0;
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3i& t : model.triangles()) {
      best =
          std::min(best, (closestPointOnTriangle(p, v[t[0]], v[t[1]], v[t[2]]) - p).squaredNorm());
      if (best <= worst) break;  // this point cannot raise the maximum
    }
    worst = std::max(worst, best);
  }
  return std::sqrt(worst);
}

}  // namespace

double surfaceDeviation(const Polyhedron& model, const Pose& motion, double spacing) {
  if (model.triangles().empty() || !(spacing > 0.0) || !motion.matrix().allFinite()) {
    return std::numeric_limits<double>::infinity();
  }
  constexpr double kMaxTests = 4.0e6;
  std::vector<Eigen::Vector3d> points;
  for (int attempt = 0; attempt < 4; ++attempt, spacing *= 2.0) {
    points = surfaceSamples(model, spacing);
    if (static_cast<double>(points.size()) * model.triangles().size() <= kMaxTests) break;
    points.clear();
  }
  if (points.empty()) return std::numeric_limits<double>::infinity();
  return std::max(oneSided(points, motion, model), oneSided(points, motion.inverse(), model));
}

}  // namespace handey
