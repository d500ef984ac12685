#pragma once
// Shared by the robot tests: Denavit-Hartenberg reference kinematics, the constant base and
// tool transforms between a URDF and a DH table, and small files written for bad-input tests.

#include <Eigen/Geometry>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/robot/arm_model.hpp"

namespace handey::test {

/// Standard (distal) DH table: T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
struct DhTable {
  std::vector<double> a, d, alpha;
};

inline Pose dhForward(const DhTable& dh, const Eigen::VectorXd& q) {
  Pose t = Pose::Identity();
  for (size_t i = 0; i < dh.a.size(); ++i) {
    t = t * Eigen::AngleAxisd(q[static_cast<int>(i)], Eigen::Vector3d::UnitZ()) *
        Eigen::Translation3d(dh.a[i], 0.0, dh.d[i]) *
        Eigen::AngleAxisd(dh.alpha[i], Eigen::Vector3d::UnitX());
  }
  return t;
}

inline Eigen::VectorXd randomQ(std::mt19937& rng, int n, double lo = -M_PI, double hi = M_PI) {
  std::uniform_real_distribution<double> u(lo, hi);
  Eigen::VectorXd q(n);
  for (int i = 0; i < n; ++i) q[i] = u(rng);
  return q;
}

/// Largest of the position error (m) and the rotation-matrix difference (Frobenius norm,
/// about sqrt(2) times the angle) between two poses.
inline double poseError(const Pose& a, const Pose& b) {
  return std::max((a.translation() - b.translation()).norm(), (a.linear() - b.linear()).norm());
}

/// Solves urdf(q) = base * dh(q) * tool for the constant base and tool transforms from a few
/// configurations: with M = urdf(q) urdf(0)^-1 and N = dh(q) dh(0)^-1, base N = M base (the
/// hand-eye equation AX = XB), so base's rotation maps N's rotation axes onto M's, and its
/// translation solves (R_M - I) t = R_base t_N - t_M; then tool = dh(0)^-1 base^-1 urdf(0).
/// The DH model is not fitted to the URDF: only these two constants are determined.
struct BaseTool {
  Pose base = Pose::Identity();
  Pose tool = Pose::Identity();
};

inline BaseTool solveBaseTool(const ArmModel& arm, const DhTable& dh, std::mt19937& rng) {
  const int n = arm.dof();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  const Pose u0 = arm.toolPose(zero);
  const Pose d0 = dhForward(dh, zero);
  std::vector<Pose> ms, ns;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  while (ms.size() < 8) {
    const Eigen::VectorXd q = randomQ(rng, n, -1.5, 1.5);
    const Pose m = arm.toolPose(q) * u0.inverse();
    const Pose nn = dhForward(dh, q) * d0.inverse();
    const Eigen::AngleAxisd am(m.linear());
    const Eigen::AngleAxisd an(nn.linear());
    if (am.angle() < 0.3 || am.angle() > M_PI - 0.3) continue;  // axis ill-defined
    h += an.axis() * am.axis().transpose();
    ms.push_back(m);
    ns.push_back(nn);
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d fix = Eigen::Matrix3d::Identity();
  fix(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() > 0 ? 1.0 : -1.0;
  const Eigen::Matrix3d rb = svd.matrixV() * fix * svd.matrixU().transpose();
  Eigen::MatrixXd a(3 * ms.size(), 3);
  Eigen::VectorXd b(3 * ms.size());
  for (size_t k = 0; k < ms.size(); ++k) {
    a.block<3, 3>(3 * k, 0) = ms[k].linear() - Eigen::Matrix3d::Identity();
    b.segment<3>(3 * k) = rb * ns[k].translation() - ms[k].translation();
  }
  BaseTool out;
  out.base.linear() = rb;
  out.base.translation() = a.colPivHouseholderQr().solve(b);
  out.tool = d0.inverse() * out.base.inverse() * u0;
  return out;
}

inline void writeFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

/// ASCII STL of an axis-aligned box of the given full size centred on the origin.
inline void writeBoxStl(const std::string& path, const Eigen::Vector3d& size) {
  const Eigen::Vector3d h = size / 2.0;
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < 8; ++i) {
    v.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  }
  const int tris[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                           {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  std::ofstream out(path);
  out << "solid box\n";
  for (const auto& t : tris) {
    const Eigen::Vector3d nrm = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).normalized();
    out << " facet normal " << nrm.x() << " " << nrm.y() << " " << nrm.z() << "\n  outer loop\n";
    for (int k = 0; k < 3; ++k) {
      out << "   vertex " << v[t[k]].x() << " " << v[t[k]].y() << " " << v[t[k]].z() << "\n";
    }
    out << "  endloop\n endfacet\n";
  }
  out << "endsolid box\n";
}

inline DhTable ur5Dh() {
  return {{0, -0.425, -0.39225, 0, 0, 0},
          {0.089159, 0, 0, 0.10915, 0.09465, 0.0823},
          {M_PI / 2, 0, 0, M_PI / 2, -M_PI / 2, 0}};
}

inline DhTable puma560Dh() {
  return {{0, 0.4318, 0.0203, 0, 0, 0},
          {0, 0, 0.15005, 0.4318, 0, 0},
          {M_PI / 2, 0, -M_PI / 2, M_PI / 2, -M_PI / 2, 0}};
}

}  // namespace handey::test
