#include "core/relations/relation_solver.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "core/collision/penetration.hpp"
#include "core/common/error.hpp"
#include "core/relations/face_overlap.hpp"

namespace handey {

const char* toString(SolveReport::Status status) {
  switch (status) {
    case SolveReport::Status::Ok:
      return "ok";
    case SolveReport::Status::Underconstrained:
      return "underconstrained";
    case SolveReport::Status::Inconsistent:
      return "inconsistent";
  }
  return "?";
}

namespace {

// Directions agree when within this angle; normals of meshes written with float coordinates,
// and poses written with six decimals (1.570796 for pi/2), carry errors near 1e-7..1e-6 rad,
// so the tolerance sits above that and far below any angle a person would mean (0.0006 deg).
constexpr double kAngleTolerance = 1e-5;
// Two normals of A name the same axis when their cross product is below this.
constexpr double kParallelTolerance = 1e-6;
// Singular values below this (relative to the largest, 1) leave a translation free.
constexpr double kRankTolerance = 1e-9;
// Planes agree within kDistanceRelative times the parts' size (plus a floor).
constexpr double kDistanceRelative = 1e-6;
constexpr double kDistanceFloor = 1e-12;
// Interpenetration allowed before a warning (issue: FCL penetration under 0.1 mm).
constexpr double kPenetrationLimit = 1e-4;

// One relation, reduced to what the algebra needs.
struct Constraint {
  Eigen::Vector3d u;           // outward normal of A's face, A frame
  Eigen::Vector3d n;           // outward normal of B's face, B frame
  std::vector<double> signs;   // allowed s in R u = s n
  bool planar = false;         // against / coplanar: also a plane equation
  double plane = 0.0;          // B's plane offset + relation offset: n . y = plane
  Eigen::Vector3d centroid_a;  // a point of A's face, A frame
};

double angleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// An orthonormal basis of the subspace spanned by `vectors`' complement, preferring B's own
// axes so that the free directions read as "along x" where they can.
std::vector<Eigen::Vector3d> niceBasis(const Eigen::MatrixXd& basis) {
  std::vector<Eigen::Vector3d> out;
  const int k = static_cast<int>(basis.cols());
  if (k == 0) return out;
  const Eigen::Matrix3d projector = basis * basis.transpose();
  std::vector<Eigen::Vector3d> candidates = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                             Eigen::Vector3d::UnitZ()};
  for (int c = 0; c < 3 && static_cast<int>(out.size()) < k; ++c) {
    std::sort(candidates.begin(), candidates.end(), [&](const auto& a, const auto& b) {
      return (projector * a).norm() > (projector * b).norm();
    });
    Eigen::Vector3d v = projector * candidates.front();
    for (const auto& w : out) v -= v.dot(w) * w;
    candidates.erase(candidates.begin());
    if (v.norm() < 1e-6) continue;
    v.normalize();
    // Keep axes pointing to the positive side of B's axes, for readable reports.
    const int dominant = static_cast<int>(v.cwiseAbs().maxCoeff() == std::abs(v.x())   ? 0
                                          : v.cwiseAbs().maxCoeff() == std::abs(v.y()) ? 1
                                                                                       : 2);
    if (v(dominant) < 0) v = -v;
    out.push_back(v);
  }
  return out;
}

struct Attempt {
  bool consistent = false;
  std::string reason;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  int free_rotations = 0;
  Eigen::Vector3d rotation_axis = Eigen::Vector3d::UnitZ();  // when free_rotations == 1
  std::vector<Eigen::Vector3d> free_translations;
};

// Rotation with R u_i = v_i for all i, nearest `reference` where a rotation stays free.
bool solveRotation(const std::vector<Eigen::Vector3d>& u, const std::vector<Eigen::Vector3d>& v,
                   const Eigen::Matrix3d& reference, Attempt& out) {
  if (u.empty()) {
    out.rotation = reference;
    out.free_rotations = 3;
    return true;
  }
  // Whether A's normals span more than one axis decides how many rotations stay free.
  double best_cross = 0.0;
  for (size_t j = 1; j < u.size(); ++j) best_cross = std::max(best_cross, u[0].cross(u[j]).norm());
  if (best_cross < kParallelTolerance) {
    // All of A's normals lie on one axis: the required directions must too, consistently.
    for (size_t j = 1; j < u.size(); ++j) {
      const double sigma = u[j].dot(u[0]) > 0 ? 1.0 : -1.0;
      const double off = angleBetween(v[j], sigma * v[0]);
      if (off > kAngleTolerance) {
        std::ostringstream ss;
        ss << "they ask one axis of A to point in two directions " << off * 180.0 / M_PI
           << " degrees apart";
        out.reason = ss.str();
        return false;
      }
    }
    const Eigen::Vector3d axis = v[0];
    const Eigen::Matrix3d r0 =
        Eigen::Quaterniond::FromTwoVectors(u[0], v[0]).normalized().toRotationMatrix();
    // Rotation about `axis` by phi, composed with r0, nearest the reference: maximise
    // trace(Rz(phi) M) with M = r0 reference^T.
    const Eigen::Matrix3d m = r0 * reference.transpose();
    const double vmv = axis.dot(m * axis);
    const double a = m.trace() - vmv;
    const double b = (skew(axis) * m).trace();
    const double phi = (std::abs(a) + std::abs(b) < 1e-15) ? 0.0 : std::atan2(b, a);
    out.rotation = Eigen::AngleAxisd(phi, axis).toRotationMatrix() * r0;
    out.free_rotations = 1;
    out.rotation_axis = axis;
    return true;
  }
  // Two independent directions fix the rotation: Wahba's problem by SVD (Kabsch).
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < u.size(); ++i) h += u[i] * v[i].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  out.rotation = svd.matrixV() * d * svd.matrixU().transpose();
  out.free_rotations = 0;
  double worst = 0.0;
  for (size_t i = 0; i < u.size(); ++i)
    worst = std::max(worst, angleBetween(out.rotation * u[i], v[i]));
  if (worst > kAngleTolerance) {
    std::ostringstream ss;
    ss << "no rotation meets the directions they impose (the angles between the faces of A "
          "differ from those between the faces of B; off by "
       << worst * 180.0 / M_PI << " degrees)";
    out.reason = ss.str();
    return false;
  }
  return true;
}

// Translation meeting every plane equation, changing the reference's translation least.
bool solveTranslation(const std::vector<const Constraint*>& planar,
                      const Eigen::Vector3d& reference, double tolerance, Attempt& out) {
  const int rows = static_cast<int>(planar.size());
  if (rows == 0) {
    out.translation = reference;
    out.free_translations = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                             Eigen::Vector3d::UnitZ()};
    return true;
  }
  Eigen::MatrixXd n(rows, 3);
  Eigen::VectorXd c(rows);
  for (int i = 0; i < rows; ++i) {
    n.row(i) = planar[i]->n.transpose();
    c(i) = planar[i]->plane - planar[i]->n.dot(out.rotation * planar[i]->centroid_a);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(n, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd& s = svd.singularValues();
  int rank = 0;
  for (int i = 0; i < s.size(); ++i) rank += s(i) > kRankTolerance * std::max(1.0, s(0)) ? 1 : 0;
  const Eigen::VectorXd rhs = c - n * reference;
  Eigen::Vector3d delta = Eigen::Vector3d::Zero();
  const Eigen::VectorXd ut_rhs = svd.matrixU().transpose() * rhs;
  for (int i = 0; i < rank; ++i) delta += svd.matrixV().col(i) * (ut_rhs(i) / s(i));
  out.translation = reference + delta;
  const double worst = (n * out.translation - c).cwiseAbs().maxCoeff();
  if (worst > tolerance) {
    std::ostringstream ss;
    ss << "they put parallel planes at different places (off by " << worst << " m)";
    out.reason = ss.str();
    return false;
  }
  out.free_translations = niceBasis(svd.matrixV().rightCols(3 - rank));
  return true;
}

// Every sign choice of the constraints in `subset` that holds; the one nearest the
// reference first.
std::vector<Attempt> solveSubset(const std::vector<Constraint>& all, const std::vector<int>& subset,
                                 const Pose& reference, double tolerance, std::string* why) {
  std::vector<int> either;
  for (int i : subset) {
    if (all[i].signs.size() > 1) either.push_back(i);
  }
  std::vector<Attempt> found;
  std::string last_reason;
  const int combos = 1 << either.size();
  for (int mask = 0; mask < combos; ++mask) {
    std::vector<Eigen::Vector3d> u, v;
    std::vector<const Constraint*> planar;
    for (int i : subset) {
      const Constraint& k = all[i];
      double sign = k.signs.front();
      const auto pos = std::find(either.begin(), either.end(), i);
      if (pos != either.end()) sign = k.signs[(mask >> (pos - either.begin())) & 1];
      u.push_back(k.u);
      v.push_back(sign * k.n);
      if (k.planar) planar.push_back(&k);
    }
    Attempt attempt;
    if (!solveRotation(u, v, reference.linear(), attempt) ||
        !solveTranslation(planar, reference.translation(), tolerance, attempt)) {
      last_reason = attempt.reason;
      continue;
    }
    attempt.consistent = true;
    found.push_back(attempt);
  }
  auto cost = [&](const Attempt& a) {
    Pose p = Pose::Identity();
    p.linear() = a.rotation;
    return rotationDistance(p, reference) + (a.translation - reference.translation()).norm();
  };
  std::stable_sort(found.begin(), found.end(),
                   [&](const Attempt& a, const Attempt& b) { return cost(a) < cost(b); });
  if (found.empty() && why) *why = last_reason;
  return found;
}

bool faceContainsPoint(const Polyhedron& part, const Face& face, const Eigen::Vector3d& p,
                       double tolerance) {
  if (std::abs(face.normal.dot(p) - face.offset) > tolerance) return false;
  for (int t : face.triangles) {
    const Eigen::Vector3i& tri = part.triangles()[t];
    const Eigen::Vector3d& a = part.vertices()[tri[0]];
    const Eigen::Vector3d& b = part.vertices()[tri[1]];
    const Eigen::Vector3d& c = part.vertices()[tri[2]];
    // Inside when p is on the inner side of the three edges (within tolerance).
    bool inside = true;
    for (const auto& [e0, e1] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
      const Eigen::Vector3d inward = face.normal.cross(e1 - e0).normalized();
      if (inward.dot(p - e0) < -tolerance) inside = false;
    }
    if (inside) return true;
  }
  return false;
}

double sizeOf(const Polyhedron& p) {
  return p.bounds().isEmpty() ? 1.0 : p.bounds().diagonal().norm();
}

}  // namespace

int resolveFeature(const Polyhedron& part, const Feature& feature, const std::string& origin,
                   const std::string& field) {
  const int count = static_cast<int>(part.faces().size());
  if (feature.face) {
    const int index = *feature.face;
    if (index < 0 || index >= count) {
      throw InputError(origin, field + ".face",
                       "face " + std::to_string(index) + " does not exist (" + part.source() +
                           " has faces 0.." + std::to_string(count - 1) + ")");
    }
    return index;
  }
  if (!feature.point.allFinite() || !feature.normal.allFinite() || feature.normal.norm() < 1e-12) {
    throw InputError(origin, field, "point and normal must be finite and the normal non-zero");
  }
  const Eigen::Vector3d normal = feature.normal.normalized();
  const double tolerance = 1e-6 * sizeOf(part) + 1e-9;
  std::vector<int> on_point, matching;
  for (const Face& face : part.faces()) {
    if (!faceContainsPoint(part, face, feature.point, tolerance)) continue;
    on_point.push_back(face.index);
    if (angleBetween(face.normal, normal) < 1e-3) matching.push_back(face.index);
  }
  std::ostringstream p;
  p << "(" << feature.point.x() << ", " << feature.point.y() << ", " << feature.point.z() << ")";
  if (matching.size() == 1) return matching.front();
  if (matching.size() > 1) {
    throw InputError(origin, field,
                     "several faces pass through the point " + p.str() +
                         " with that normal: name the face by index");
  }
  if (on_point.empty()) {
    throw InputError(origin, field + ".point",
                     "no face of " + part.source() + " passes through the point " + p.str());
  }
  std::ostringstream n;
  const Eigen::Vector3d& actual = part.faces()[on_point.front()].normal;
  n << "the face through " << p.str() << " (face " << on_point.front() << ") has outward normal ("
    << actual.x() << ", " << actual.y() << ", " << actual.z() << "), not (" << normal.x() << ", "
    << normal.y() << ", " << normal.z() << ")";
  throw InputError(origin, field + ".normal", n.str());
}

SolveReport solveRelations(const SolveRequest& request) {
  const auto start = std::chrono::steady_clock::now();
  if (!request.part_a || !request.part_b) {
    throw InputError("", "relations", "both parts are needed to solve relations");
  }
  const Polyhedron& a = *request.part_a;
  const Polyhedron& b = *request.part_b;
  SolveReport report;
  if (request.stop.stopNow()) {
    report.stage.finish(request.stop.status(), "stopped before solving the relations");
    return report;
  }
  std::vector<Constraint> constraints;
  for (size_t i = 0; i < request.relations.size(); ++i) {
    const Relation& r = request.relations[i];
    const std::string field = "relations[" + std::to_string(i) + "]";
    const int fa = resolveFeature(a, r.a, r.origin, field + ".a");
    const int fb = resolveFeature(b, r.b, r.origin, field + ".b");
    report.face_a.push_back(fa);
    report.face_b.push_back(fb);
    const Face& face_a = a.faces()[fa];
    const Face& face_b = b.faces()[fb];
    Constraint k;
    k.u = face_a.normal;
    k.n = face_b.normal;
    k.centroid_a = face_a.centroid;
    switch (r.type) {
      case RelationType::Against:
        k.signs = {-1.0};
        k.planar = true;
        break;
      case RelationType::Coplanar:
        k.signs = {1.0};
        k.planar = true;
        break;
      case RelationType::Parallel:
        k.signs = r.sense == Sense::Same       ? std::vector<double>{1.0}
                  : r.sense == Sense::Opposite ? std::vector<double>{-1.0}
                                               : std::vector<double>{-1.0, 1.0};
        break;
    }
    k.plane = face_b.offset + r.offset;
    constraints.push_back(k);
  }
  const double tolerance = kDistanceRelative * std::max(sizeOf(a), sizeOf(b)) + kDistanceFloor;

  std::vector<int> everything(constraints.size());
  for (size_t i = 0; i < everything.size(); ++i) everything[i] = static_cast<int>(i);
  std::string why;
  std::vector<Attempt> solutions =
      solveSubset(constraints, everything, request.reference, tolerance, &why);
  if (solutions.empty()) {
    report.status = SolveReport::Status::Inconsistent;
    // The smallest subset that already fails names the conflict.
    const int n = static_cast<int>(constraints.size());
    bool named = false;
    for (int size = 1; size <= n && !named && n <= 16; ++size) {
      std::vector<bool> pick(n, false);
      std::fill(pick.begin(), pick.begin() + size, true);
      do {
        std::vector<int> subset;
        for (int i = 0; i < n; ++i) {
          if (pick[i]) subset.push_back(i);
        }
        std::string reason;
        if (solveSubset(constraints, subset, request.reference, tolerance, &reason).empty()) {
          report.conflicts = subset;
          report.conflict_reason = reason;
          named = true;
          break;
        }
      } while (std::prev_permutation(pick.begin(), pick.end()));
    }
    if (!named) {
      report.conflicts = everything;
      report.conflict_reason = why;
    }
    report.pose_rel = request.reference;
    report.pose_world = request.b_world * report.pose_rel;
  } else {
    const Attempt& best = solutions.front();
    report.pose_rel.linear() = best.rotation;
    report.pose_rel.translation() = best.translation;
    report.pose_world = request.b_world * report.pose_rel;
    for (size_t i = 1; i < solutions.size(); ++i) {
      Pose alt = Pose::Identity();
      alt.linear() = solutions[i].rotation;
      alt.translation() = solutions[i].translation;
      report.alternatives.push_back(alt);
    }
    std::ostringstream chosen;
    for (const Eigen::Vector3d& axis : best.free_translations) {
      FreeDof dof;
      dof.kind = FreeDof::Kind::Translation;
      dof.axis = axis;
      std::ostringstream ss;
      ss << "kept from the reference: " << axis.dot(best.translation) << " m along the axis";
      dof.chosen = ss.str();
      report.free_dof.push_back(dof);
    }
    auto addRotation = [&](const Eigen::Vector3d& axis, const std::string& text) {
      FreeDof dof;
      dof.kind = FreeDof::Kind::Rotation;
      dof.axis = axis;
      dof.point = best.translation;
      dof.chosen = text;
      report.free_dof.push_back(dof);
    };
    if (best.free_rotations == 1) {
      addRotation(best.rotation_axis, "angle chosen nearest the reference orientation");
    } else if (best.free_rotations == 3) {
      for (int k = 0; k < 3; ++k) {
        addRotation(Eigen::Vector3d::Unit(k), "orientation kept from the reference");
      }
    }
    report.status =
        report.free_dof.empty() ? SolveReport::Status::Ok : SolveReport::Status::Underconstrained;
    if (!report.alternatives.empty()) {
      report.warnings.push_back(std::to_string(report.alternatives.size()) +
                                " other discrete solution(s) satisfy the relations; the one "
                                "nearest the reference was chosen");
    }
  }

  // Residual of every relation at the reported pose.
  for (size_t i = 0; i < constraints.size(); ++i) {
    const Constraint& k = constraints[i];
    const Eigen::Vector3d ru = report.pose_rel.linear() * k.u;
    RelationResidual res;
    res.angle = angleBetween(ru, k.signs.front() * k.n);
    if (k.signs.size() > 1)
      res.angle = std::min(res.angle, angleBetween(ru, -k.signs.front() * k.n));
    if (k.planar) {
      res.distance = std::abs(k.n.dot(report.pose_rel * k.centroid_a) - k.plane);
    }
    report.residuals.push_back(res);
  }

  if (request.check_contact && report.status != SolveReport::Status::Inconsistent) {
    for (size_t i = 0; i < request.relations.size(); ++i) {
      if (request.relations[i].type != RelationType::Against) continue;
      const double overlap =
          faceOverlapArea(a, report.face_a[i], report.pose_rel, b, report.face_b[i]);
      if (overlap <= 1e-12 * std::max(1.0, sizeOf(b) * sizeOf(b))) {
        report.warnings.push_back(describe(request.relations[i], request.name_a, request.name_b,
                                           report.face_a[i], report.face_b[i]) +
                                  ": the faces do not touch (their outlines do not overlap)");
      }
    }
    const double depth = penetrationDepth(a, report.pose_world, b, request.b_world);
    if (depth > kPenetrationLimit) {
      std::ostringstream ss;
      ss << request.name_a << " and " << request.name_b << " interpenetrate by " << depth * 1000.0
         << " mm at the solved pose";
      report.warnings.push_back(ss.str());
    }
  }
  if (report.status == SolveReport::Status::Inconsistent)
    report.stage.finish(StageStatus::NoSolution, report.conflict_reason);
  else
    report.stage.finish(StageStatus::Ok);
  report.stage.timing.total_ms = msSince(start);
  return report;
}

}  // namespace handey
