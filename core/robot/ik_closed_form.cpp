// Closed-form inverse kinematics on the joint axes of the chain at q = 0 (product of
// exponentials), so base and tool transforms, joint zero offsets and axis signs need no
// Denavit-Hartenberg bookkeeping. Both structures reduce to the same three pieces:
//  * joint 1 from the offset, along the parallel axes, of a point the later joints cannot
//    move off its plane (the wrist centre, or the intersection of axes 5 and 6);
//  * a planar two-link problem for the two parallel joints that follow (elbow up/down);
//  * the wrist angles from one sinusoidal equation and two rotations about known axes.
// Every step is an atan2 of well-conditioned quantities, so the only loss of precision is
// at the singularities, where the free angle takes the seed's value.

#include <algorithm>
#include <cstdio>
#include <string>

#include "core/robot/ik_internal.hpp"

namespace handey::ik_detail {
namespace {

// Axes closer to parallel (rad) or lines closer to intersecting (m) than this are taken as
// such. Real URDFs write pi/2 with 9 digits, which leaves ~1e-9 of error: such a model gets
// the closed form followed by a Newton polish against the exact chain.
constexpr double kStructureTolerance = 1e-7;
constexpr double kExactStructure = 1e-13;
// Non-degeneracy: axes that must not be parallel, links that must have length.
constexpr double kMinAngle = 1e-3;
constexpr double kMinLength = 1e-6;
// An equation a cos x + b sin x = c whose amplitude is below this has every x as solution:
// the singular angle is then free (its error on the pose stays below this, in m or rad).
constexpr double kFreeAmplitude = 1e-12;
// Branches within about 1e-6 (rad or m) of a singularity are flagged.
constexpr double kNearAmplitude = 1e-6;
constexpr double kNearTangent = 5e-13;  // 1 - cos(1e-6)
// A pose beyond reach by this relative amount is still solved (round-off at full stretch).
constexpr double kReachSlack = 1e-10;
// Residual a polished branch of an approximately structured arm must reach.
constexpr double kAccept = 1e-10;

// An angle with its cosine and sine, so rotations need no further trigonometry.
struct Turn {
  double angle = 0.0, c = 1.0, s = 0.0;
};

Turn turnOf(double angle) { return {angle, std::cos(angle), std::sin(angle)}; }

// The turn about unit k that carries a onto b (their components perpendicular to k).
Turn turnAbout(const Eigen::Vector3d& k, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double y = k.dot(a.cross(b));
  const double x = a.dot(b) - k.dot(a) * k.dot(b);
  const double h = std::sqrt(x * x + y * y);  // std::hypot is several times slower
  if (!(h > 0.0)) return {};
  return {std::atan2(y, x), x / h, y / h};
}

// Rodrigues' formula.
Eigen::Matrix3d rot(const Eigen::Vector3d& k, const Turn& t) {
  Eigen::Matrix3d r = (1.0 - t.c) * (k * k.transpose());
  r.diagonal().array() += t.c;
  r(0, 1) -= t.s * k.z();
  r(1, 0) += t.s * k.z();
  r(0, 2) += t.s * k.y();
  r(2, 0) -= t.s * k.y();
  r(1, 2) -= t.s * k.x();
  r(2, 1) += t.s * k.x();
  return r;
}

Eigen::Vector3d perpendicular(const Eigen::Vector3d& v, const Eigen::Vector3d& k) {
  return v - k.dot(v) * k;
}

// A unit vector perpendicular to the unit vector k.
Eigen::Vector3d anyPerpendicular(const Eigen::Vector3d& k) {
  const Eigen::Vector3d trial =
      std::abs(k.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return perpendicular(trial, k).normalized();
}

struct Roots {
  int n = 0;  // 0, 1 or 2 roots; `free` means every angle is a root
  bool free = false;
  bool near = false;  // at or near a double root or a vanishing amplitude
  Turn x[2];
  // The root, or at a free angle the seed's joint value (0 without seed) moved into the
  // joint's limits, so the singular branch is not lost to them.
  Turn pick(int i, const IkJoints* seed, const Axis& axis, int joint) const {
    if (!free) return x[i];
    return turnOf(std::clamp(seed ? (*seed)[joint] : 0.0, axis.lower, axis.upper));
  }
};

// Solutions of a cos x + b sin x = c.
Roots sinusoid(double a, double b, double c) {
  Roots r;
  const double amplitude = std::sqrt(a * a + b * b);
  if (amplitude < kFreeAmplitude) {
    r.free = std::abs(c) < kFreeAmplitude;
    r.near = true;
    r.n = r.free ? 1 : 0;
    return r;
  }
  double s = c / amplitude;
  if (std::abs(s) > 1.0) {
    if (std::abs(s) > 1.0 + kReachSlack) return r;
    s = std::copysign(1.0, s);
  }
  r.near = amplitude < kNearAmplitude || 1.0 - std::abs(s) < kNearTangent;
  // x = phi +- delta with cos(phi), sin(phi) = (a, b) / amplitude and cos(delta) = s.
  const double cp = a / amplitude, sp = b / amplitude;
  const double sd = std::sqrt((1.0 - s) * (1.0 + s));
  const double c0 = cp * s - sp * sd, s0 = sp * s + cp * sd;
  const double c1 = cp * s + sp * sd, s1 = sp * s - cp * sd;
  r.x[0] = {std::atan2(s0, c0), c0, s0};
  r.x[1] = {std::atan2(s1, c1), c1, s1};
  r.n = sd == 0.0 ? 1 : 2;
  return r;
}

// Angle of joint 1 placing `point` (fixed under the later joints up to rotations about
// axes parallel to y) at `target`: (R1 y) . (target - p1) = y . (point - p1).
struct Shoulder {
  Eigen::Vector3d w1, p1, y, y_perp, w1_cross_y;
  double y_along = 0.0;  // w1 . y
  double offset = 0.0;   // y . (point - p1)

  void init(const Axis& a1, const Eigen::Vector3d& y_axis, const Eigen::Vector3d& point) {
    w1 = a1.w;
    p1 = a1.p;
    y = y_axis;
    y_along = w1.dot(y);
    y_perp = y - y_along * w1;
    w1_cross_y = w1.cross(y);
    offset = y.dot(point - p1);
  }
  Roots solve(const Eigen::Vector3d& target) const {
    const Eigen::Vector3d v = target - p1;
    return sinusoid(y_perp.dot(v), w1_cross_y.dot(v), offset - y_along * w1.dot(v));
  }
};

// Two parallel joints (axes a and b, direction y) moving `point` (first by b, then by a) to a
// target: the distance to axis a fixes joint b, then the direction fixes joint a.
struct Planar {
  Eigen::Vector3d pa, wa, pb, wb, y, point;
  Eigen::Vector3d link_a, link_b;  // (pb - pa) and (point - pb), perpendicular to y
  double la2 = 0.0, lb2 = 0.0;
  Eigen::Vector3d wb_cross_link_b;

  void init(const Axis& a, const Axis& b, const Eigen::Vector3d& moved) {
    pa = a.p;
    wa = a.w;
    pb = b.p;
    wb = b.w;
    y = a.w;
    point = moved;
    link_a = perpendicular(pb - pa, y);
    link_b = perpendicular(point - pb, y);
    la2 = link_a.squaredNorm();
    lb2 = link_b.squaredNorm();
    wb_cross_link_b = wb.cross(link_b);
  }
  // Joint b roots for the target; joint a follows from jointA().
  Roots solve(const Eigen::Vector3d& target) const {
    const double d2 = perpendicular(target - pa, y).squaredNorm();
    return sinusoid(link_a.dot(link_b), link_a.dot(wb_cross_link_b), 0.5 * (d2 - la2 - lb2));
  }
  Turn jointA(const Eigen::Vector3d& target, const Turn& qb) const {
    const Eigen::Vector3d moved = pb - pa + rot(wb, qb) * (point - pb);
    return turnAbout(wa, moved, target - pa);
  }
};

// Closest point of a set of lines and the largest distance from it to any of them.
Eigen::Vector3d closestPoint(const Axis* const* lines, int n, double& spread) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d proj =
        Eigen::Matrix3d::Identity() - lines[i]->w * lines[i]->w.transpose();
    m += proj;
    rhs += proj * lines[i]->p;
  }
  Eigen::Vector3d c = m.colPivHouseholderQr().solve(rhs);
  spread = 0.0;
  for (int i = 0; i < n; ++i) {
    spread = std::max(spread, perpendicular(c - lines[i]->p, lines[i]->w).norm());
  }
  return c;
}

std::string fmt(const char* format, double a, double b = 0.0, double c = 0.0, double d = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b, c, d);
  return buf;
}

double parallelism(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return a.cross(b).norm();  // sin of the angle between the lines
}

// Shared by both closed forms: the chain, the polish of approximately structured arms, and
// the final bookkeeping of one branch.
struct ClosedFormBase : IkSolver::Impl {
  bool polish = false;
  Pose home_inv = Pose::Identity();

  bool emit(const Pose& target, IkJoints q, std::uint8_t flags, IkSolutions& out) const {
    for (int i = 0; i < 6; ++i) q[i] = wrapAngle(q[i]);
    if (polish && refine(chain, target, q, 20, 1e-15, 1e-12) > kAccept) return false;
    appendWithinLimits(chain, q, flags, out);
    return true;
  }
};

// Spherical wrist: joint 1, then joints 2 and 3 (parallel) place the wrist centre, then the
// wrist's three intersecting axes give the orientation.
struct SphericalWristSolver : ClosedFormBase {
  Eigen::Vector3d centre;  // where axes 4, 5, 6 meet
  Shoulder shoulder;
  Planar arm;
  Eigen::Vector3d w4, w5, w6, w5_perp4, w4_cross_w5, e6;
  double w45 = 0.0, w56 = 0.0;

  void solve(const Pose& target, const IkJoints* seed, IkSolutions& out) const override {
    const Pose n = target * home_inv;  // = E1 ... E6
    const Eigen::Vector3d wc = n * centre;
    const char* why = "the wrist centre is closer to joint 1's axis than the shoulder offset";
    int branches = 0;
    const Roots r1 = shoulder.solve(wc);
    for (int i1 = 0; i1 < r1.n; ++i1) {
      const Turn q1 = r1.pick(i1, seed, chain.axes[0], 0);
      const Eigen::Matrix3d rot1 = rot(chain.axes[0].w, q1);
      const Eigen::Vector3d wc1 = shoulder.p1 + rot1.transpose() * (wc - shoulder.p1);
      const Roots r3 = arm.solve(wc1);
      if (r3.n == 0) why = "the wrist centre is out of reach of the arm (too far or too near)";
      for (int i3 = 0; i3 < r3.n; ++i3) {
        const Turn q3 = r3.pick(i3, nullptr, chain.axes[2], 2);
        const Turn q2 = arm.jointA(wc1, q3);
        const Eigen::Matrix3d r123 = rot1 * rot(chain.axes[1].w, q2) * rot(chain.axes[2].w, q3);
        const Eigen::Matrix3d r456 = r123.transpose() * n.linear();
        const Eigen::Vector3d v6 = r456 * w6;
        // (R4 w5) . v6 = w5 . w6: the wrist must carry axis 6 onto v6.
        const Roots r4 = sinusoid(w5_perp4.dot(v6), w4_cross_w5.dot(v6), w56 - w45 * w4.dot(v6));
        if (r4.n == 0) why = "the orientation is out of reach of the wrist";
        for (int i4 = 0; i4 < r4.n; ++i4) {
          const Turn q4 = r4.pick(i4, seed, chain.axes[3], 3);
          const Eigen::Matrix3d rot4 = rot(w4, q4);
          const Turn q5 = turnAbout(w5, w6, rot4.transpose() * v6);
          const Eigen::Matrix3d r6 = (rot4 * rot(w5, q5)).transpose() * r456;
          const double q6 = turnAbout(w6, e6, r6 * e6).angle;
          std::uint8_t flags = kIkRegular;
          if (r1.near) flags |= kIkShoulderSingular;
          if (r3.near) flags |= kIkElbowSingular;
          if (r4.near) flags |= kIkWristSingular;
          IkJoints q;
          q << q1.angle, q2.angle, q3.angle, q4.angle, q5.angle, q6;
          if (emit(target, q, flags, out)) ++branches;
        }
      }
    }
    finish(out, branches, IkSolutions::Status::Unreachable, why);
  }
};

// UR type: joints 2, 3, 4 parallel and axes 5, 6 meeting at a point. Joint 1 from that
// point's offset along the parallel axes; joint 6 then joint 5 from the direction of the
// parallel axes seen from the tool; the sum of joints 2-4 from the remaining rotation; joints
// 2 and 3 place axis 4; joint 4 closes the sum.
struct UrSolver : ClosedFormBase {
  Eigen::Vector3d centre;  // where axes 5 and 6 meet
  Shoulder shoulder;
  Planar arm;
  Eigen::Vector3d y, ey, w5, w6;
  double w56 = 0.0;
  double sign3 = 1.0, sign4 = 1.0;

  void solve(const Pose& target, const IkJoints* seed, IkSolutions& out) const override {
    const Pose n = target * home_inv;
    const Eigen::Vector3d pc = n * centre;
    const char* why = "axes 5 and 6 would meet closer to joint 1's axis than the arm's offset";
    int branches = 0;
    const Roots r1 = shoulder.solve(pc);
    for (int i1 = 0; i1 < r1.n; ++i1) {
      const Turn q1 = r1.pick(i1, seed, chain.axes[0], 0);
      const Eigen::Matrix3d rot1 = rot(chain.axes[0].w, q1);
      const Eigen::Matrix3d x = rot1.transpose() * n.linear();  // = R234 R5 R6
      const Eigen::Vector3d g = x.transpose() * y;              // R6 g = R5^T y
      // w5 . (R6 g) = w5 . y
      const double g6 = w6.dot(g);
      const Roots r6 = sinusoid(w5.dot(g) - g6 * w56, g.dot(w5.cross(w6)), w5.dot(y) - g6 * w56);
      if (r6.n == 0) why = "the orientation is out of reach of the wrist";
      for (int i6 = 0; i6 < r6.n; ++i6) {
        const Turn q6 = r6.pick(i6, seed, chain.axes[5], 5);
        const Eigen::Matrix3d rot6 = rot(w6, q6);
        const Turn q5 = turnAbout(w5, rot6 * g, y);
        const Eigen::Matrix3d r234 = x * (rot(w5, q5) * rot6).transpose();
        const double theta = turnAbout(y, ey, r234 * ey).angle;
        const Eigen::Vector3d pc1 = shoulder.p1 + rot1.transpose() * (pc - shoulder.p1);
        const Eigen::Vector3d p4 = pc1 - r234 * (centre - chain.axes[3].p);
        const Roots r3 = arm.solve(p4);
        if (r3.n == 0) why = "the wrist is out of reach of the arm (too far or too near)";
        for (int i3 = 0; i3 < r3.n; ++i3) {
          const Turn q3 = r3.pick(i3, nullptr, chain.axes[2], 2);
          const Turn q2 = arm.jointA(p4, q3);
          const double q4 = sign4 * (theta - q2.angle - sign3 * q3.angle);
          std::uint8_t flags = kIkRegular;
          if (r1.near) flags |= kIkShoulderSingular;
          if (r3.near) flags |= kIkElbowSingular;
          if (r6.near) flags |= kIkWristSingular;
          IkJoints q;
          q << q1.angle, q2.angle, q3.angle, q4, q5.angle, q6.angle;
          if (emit(target, q, flags, out)) ++branches;
        }
      }
    }
    finish(out, branches, IkSolutions::Status::Unreachable, why);
  }
};

std::unique_ptr<IkSolver::Impl> trySphericalWrist(const Chain& chain, std::string& why) {
  const auto& a = chain.axes;
  const double par23 = parallelism(a[1].w, a[2].w);
  if (par23 > kStructureTolerance) {
    why = fmt("axes 2 and 3 are not parallel (%.3g rad apart)", std::asin(std::min(1.0, par23)));
    return nullptr;
  }
  if (parallelism(a[0].w, a[1].w) < kMinAngle) {
    why = "axis 1 is parallel to axes 2 and 3";
    return nullptr;
  }
  if (parallelism(a[3].w, a[4].w) < kMinAngle || parallelism(a[4].w, a[5].w) < kMinAngle) {
    why = "two consecutive wrist axes are parallel";
    return nullptr;
  }
  const Axis* wrist[3] = {&a[3], &a[4], &a[5]};
  double spread = 0.0;
  const Eigen::Vector3d centre = closestPoint(wrist, 3, spread);
  if (spread > kStructureTolerance) {
    why = fmt("axes 4, 5, 6 do not meet in one point (%.3g m apart)", spread);
    return nullptr;
  }
  auto s = std::make_unique<SphericalWristSolver>();
  s->chain = chain;
  s->home_inv = chain.home.inverse();
  s->centre = centre;
  s->shoulder.init(a[0], a[1].w, centre);
  s->arm.init(a[1], a[2], centre);
  if (s->arm.la2 < kMinLength * kMinLength || s->arm.lb2 < kMinLength * kMinLength) {
    why = "the upper arm or the forearm has no length";
    return nullptr;
  }
  s->w4 = a[3].w;
  s->w5 = a[4].w;
  s->w6 = a[5].w;
  s->w45 = s->w4.dot(s->w5);
  s->w56 = s->w5.dot(s->w6);
  s->w5_perp4 = perpendicular(s->w5, s->w4);
  s->w4_cross_w5 = s->w4.cross(s->w5);
  s->e6 = anyPerpendicular(s->w6);
  s->polish = std::max(par23, spread) > kExactStructure;
  s->kind = IkKind::SphericalWrist;
  s->description =
      fmt("spherical wrist at (%.6g, %.6g, %.6g) m in the base frame", centre.x(), centre.y(),
          centre.z()) +
      fmt(", shoulder offset %.6g m, upper arm %.6g m, forearm %.6g m", s->shoulder.offset,
          std::sqrt(s->arm.la2), std::sqrt(s->arm.lb2)) +
      (s->polish ? fmt("; structure exact to %.2g, branches polished", std::max(par23, spread))
                 : std::string());
  return s;
}

std::unique_ptr<IkSolver::Impl> tryUr(const Chain& chain, std::string& why) {
  const auto& a = chain.axes;
  const double par = std::max(parallelism(a[1].w, a[2].w), parallelism(a[1].w, a[3].w));
  if (par > kStructureTolerance) {
    why = fmt("axes 2, 3, 4 are not parallel (%.3g rad apart)", std::asin(std::min(1.0, par)));
    return nullptr;
  }
  if (parallelism(a[0].w, a[1].w) < kMinAngle || parallelism(a[4].w, a[1].w) < kMinAngle ||
      parallelism(a[5].w, a[4].w) < kMinAngle) {
    why = "axis 1 or 5 is parallel to axes 2-4, or axis 6 to axis 5";
    return nullptr;
  }
  const Axis* wrist[2] = {&a[4], &a[5]};
  double spread = 0.0;
  const Eigen::Vector3d centre = closestPoint(wrist, 2, spread);
  if (spread > kStructureTolerance) {
    why = fmt("axes 5 and 6 do not meet (%.3g m apart)", 2.0 * spread);
    return nullptr;
  }
  auto s = std::make_unique<UrSolver>();
  s->chain = chain;
  s->home_inv = chain.home.inverse();
  s->centre = centre;
  s->y = a[1].w;
  s->ey = anyPerpendicular(s->y);
  s->shoulder.init(a[0], s->y, centre);
  s->arm.init(a[1], a[2], a[3].p);
  if (s->arm.la2 < kMinLength * kMinLength || s->arm.lb2 < kMinLength * kMinLength) {
    why = "the upper arm or the forearm has no length";
    return nullptr;
  }
  s->w5 = a[4].w;
  s->w6 = a[5].w;
  s->w56 = s->w5.dot(s->w6);
  s->sign3 = a[2].w.dot(s->y) > 0.0 ? 1.0 : -1.0;
  s->sign4 = a[3].w.dot(s->y) > 0.0 ? 1.0 : -1.0;
  s->polish = std::max(par, spread) > kExactStructure;
  s->kind = IkKind::UrType;
  s->description =
      fmt("UR type: axes 2-4 parallel, axes 5 and 6 meet at (%.6g, %.6g, %.6g) m at q = 0",
          centre.x(), centre.y(), centre.z()) +
      fmt(", offset along axes 2-4 %.6g m, upper arm %.6g m, forearm %.6g m", s->shoulder.offset,
          std::sqrt(s->arm.la2), std::sqrt(s->arm.lb2)) +
      (s->polish ? fmt("; structure exact to %.2g, branches polished", std::max(par, spread))
                 : std::string());
  return s;
}

}  // namespace

std::unique_ptr<IkSolver::Impl> makeClosedForm(const Chain& chain, std::string& why) {
  std::string why_spherical, why_ur;
  if (auto s = trySphericalWrist(chain, why_spherical)) return s;
  if (auto s = tryUr(chain, why_ur)) return s;
  why = "no spherical wrist (" + why_spherical + ") and not UR type (" + why_ur + ")";
  return nullptr;
}

}  // namespace handey::ik_detail
