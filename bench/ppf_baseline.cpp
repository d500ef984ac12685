#include "bench/ppf_baseline.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/flann.hpp>
#include <opencv2/surface_matching.hpp>
#include <opencv2/surface_matching/ppf_helpers.hpp>
#include <random>
#include <sstream>
#include <vector>

#include "core/common/contract.hpp"
#include "core/common/error.hpp"

namespace handey {
namespace {

using Clock = std::chrono::steady_clock;

// Area-weighted random points on the surface, each with its triangle's outward normal:
// an N x 6 float matrix (x, y, z, nx, ny, nz) in the model's frame.
cv::Mat surfaceCloud(const Polyhedron& model, int samples, uint64_t seed) {
  const auto& vertices = model.vertices();
  const auto& triangles = model.triangles();
  std::vector<double> cumulative;
  cumulative.reserve(triangles.size());
  double total = 0.0;
  for (const Eigen::Vector3i& t : triangles) {
    total += 0.5 * (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).norm();
    cumulative.push_back(total);
  }
  cv::Mat cloud(samples, 6, CV_32F);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < samples; ++i) {
    const double pick = unit(rng) * total;
    const size_t k =
        std::min(triangles.size() - 1,
                 static_cast<size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), pick) -
                                     cumulative.begin()));
    const Eigen::Vector3i& t = triangles[k];
    double a = unit(rng), b = unit(rng);
    if (a + b > 1.0) a = 1.0 - a, b = 1.0 - b;
    const Eigen::Vector3d& p0 = vertices[t[0]];
    const Eigen::Vector3d p = p0 + a * (vertices[t[1]] - p0) + b * (vertices[t[2]] - p0);
    const Eigen::Vector3d n = (vertices[t[1]] - p0).cross(vertices[t[2]] - p0).normalized();
    float* row = cloud.ptr<float>(i);
    for (int j = 0; j < 3; ++j) {
      row[j] = static_cast<float>(p[j]);
      row[3 + j] = static_cast<float>(n[j]);
    }
  }
  return cloud;
}

Pose toPose(const cv::Matx44d& m) {
  Pose pose = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pose.linear()(r, c) = m(r, c);
    pose.translation()(r) = m(r, 3);
  }
  // The closest rotation (polar decomposition): OpenCV's poses can be scaled rotations.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(pose.linear(),
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) *= -1.0;
    r = u * svd.matrixV().transpose();
  }
  pose.linear() = r;
  return pose;
}

struct Cluster {
  Pose pose = Pose::Identity();
  double votes = 0.0;
};

// Greedy pose clustering in vote order: a pose joins the first cluster whose first pose is
// within both thresholds; a cluster's pose is the vote-weighted mean of its members
// (translations, and quaternions turned onto the first member's hemisphere, renormalised).
// Sorted by total votes, most first.
std::vector<Cluster> clusterPoses(const std::vector<cv::ppf_match_3d::Pose3DPtr>& raw,
                                  double max_distance, double max_angle) {
  struct Member {
    Eigen::Quaterniond q;
    Eigen::Vector3d t;
    double votes;
  };
  std::vector<Member> members;
  for (const auto& p : raw) {
    const Pose pose = toPose(p->pose);
    members.push_back(
        {Eigen::Quaterniond(pose.linear()), pose.translation(), static_cast<double>(p->numVotes)});
  }
  std::stable_sort(members.begin(), members.end(),
                   [](const Member& a, const Member& b) { return a.votes > b.votes; });
  struct Group {
    Member first;
    Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
    Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
    double votes = 0.0;
  };
  std::vector<Group> groups;
  for (const Member& m : members) {
    Group* home = nullptr;
    for (Group& g : groups) {
      if ((g.first.t - m.t).norm() <= max_distance && g.first.q.angularDistance(m.q) <= max_angle) {
        home = &g;
        break;
      }
    }
    if (!home) {
      groups.push_back(Group{m});
      home = &groups.back();
    }
    const double sign = home->first.q.coeffs().dot(m.q.coeffs()) < 0 ? -1.0 : 1.0;
    home->q_sum += sign * m.votes * m.q.coeffs();
    home->t_sum += m.votes * m.t;
    home->votes += m.votes;
  }
  std::vector<Cluster> clusters;
  for (const Group& g : groups) {
    Cluster c;
    const double w = g.votes > 0 ? g.votes : 1.0;
    Eigen::Quaterniond q(Eigen::Vector4d(g.q_sum / w));
    q = q.norm() > 1e-12 ? q.normalized() : g.first.q;
    c.pose.linear() = q.toRotationMatrix();
    c.pose.translation() = g.votes > 0 ? Eigen::Vector3d(g.t_sum / w) : g.first.t;
    c.votes = g.votes;
    clusters.push_back(c);
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const Cluster& a, const Cluster& b) { return a.votes > b.votes; });
  return clusters;
}

// OpenCV's global thread count, set to one for a measurement and restored afterwards.
class SingleThread {
 public:
  SingleThread() : saved_(cv::getNumThreads()) { cv::setNumThreads(1); }
  ~SingleThread() { cv::setNumThreads(saved_); }
  SingleThread(const SingleThread&) = delete;
  SingleThread& operator=(const SingleThread&) = delete;

 private:
  int saved_;
};

}  // namespace

struct PpfBaseline::Impl {
  PolyhedronPtr model;
  PpfOptions options;
  cv::Mat model_cloud;    // full surface cloud
  cv::Mat model_sampled;  // as OpenCV trains on it, for ICP
  std::unique_ptr<cv::ppf_match_3d::PPF3DDetector> detector;
  double training_s = 0.0;
  int model_points = 0;
  double model_step = 0.0;        // absolute sampling distance of the model (m)
  double cluster_distance = 0.0;  // m
  double cluster_angle = 0.0;     // rad
};

PpfBaseline::PpfBaseline(PolyhedronPtr model, const PpfOptions& options)
    : impl_(std::make_unique<Impl>()) {
  HANDEY_THROW_UNLESS(model != nullptr, "", "model", "no part model given");
  model->requireClosed("PPF model");
  HANDEY_THROW_UNLESS(options.relative_sampling_step > 0 && options.relative_sampling_step < 1, "",
                      "relative_sampling_step", "must be in (0, 1)");
  HANDEY_THROW_UNLESS(options.relative_distance_step > 0 && options.relative_distance_step < 1, "",
                      "relative_distance_step", "must be in (0, 1)");
  HANDEY_THROW_UNLESS(options.num_angles >= 4, "", "num_angles", "must be >= 4");
  HANDEY_THROW_UNLESS(options.model_samples >= 100, "", "model_samples", "must be >= 100");
  HANDEY_THROW_UNLESS(options.pixel_stride >= 1, "", "pixel_stride", "must be >= 1");
  HANDEY_THROW_UNLESS(options.normal_neighbors >= 3, "", "normal_neighbors", "must be >= 3");
  impl_->model = std::move(model);
  impl_->options = options;
  impl_->model_cloud = surfaceCloud(*impl_->model, options.model_samples, options.seed);
  impl_->detector = std::make_unique<cv::ppf_match_3d::PPF3DDetector>(
      options.relative_sampling_step, options.relative_distance_step, options.num_angles);
  // Each raw pose its own cluster (see locate()).
  impl_->detector->setSearchParams(1e-9, 1e-9, false);
  const SingleThread single;
  const auto start = Clock::now();
  impl_->detector->trainModel(impl_->model_cloud);
  impl_->training_s = msSince(start) / 1000.0;
  // The count OpenCV trains on: the same voxel sampling as trainModel's.
  cv::Vec2f xr, yr, zr;
  {
    cv::Mat points = impl_->model_cloud.colRange(0, 3);
    double lo[3], hi[3];
    for (int j = 0; j < 3; ++j) cv::minMaxLoc(points.col(j), &lo[j], &hi[j]);
    xr = {static_cast<float>(lo[0]), static_cast<float>(hi[0])};
    yr = {static_cast<float>(lo[1]), static_cast<float>(hi[1])};
    zr = {static_cast<float>(lo[2]), static_cast<float>(hi[2])};
    // Cells are extent / N per axis with N = 1 / step: the largest extent sets the coarsest.
    impl_->model_step =
        options.relative_sampling_step * std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
    // Drost et al.: poses within a tenth of the diameter and one angle step are one cluster.
    impl_->cluster_distance =
        0.1 * std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                        (hi[2] - lo[2]) * (hi[2] - lo[2]));
    impl_->cluster_angle = 2.0 * M_PI / options.num_angles;
  }
  impl_->model_sampled = cv::ppf_match_3d::samplePCByQuantization(
      impl_->model_cloud, xr, yr, zr, static_cast<float>(options.relative_sampling_step));
  impl_->model_points = impl_->model_sampled.rows;
}

PpfBaseline::~PpfBaseline() = default;

double PpfBaseline::trainingSeconds() const { return impl_->training_s; }
int PpfBaseline::modelPoints() const { return impl_->model_points; }
const PpfOptions& PpfBaseline::options() const { return impl_->options; }

std::string PpfBaseline::settings() const {
  const PpfOptions& o = impl_->options;
  std::ostringstream s;
  s << "relativeSamplingStep " << o.relative_sampling_step << ", relativeDistanceStep "
    << o.relative_distance_step << ", numAngles " << o.num_angles << ", relativeSceneSampleStep "
    << o.relative_scene_sample_step << ", relativeSceneDistance "
    << (o.relative_scene_distance > 0
            ? std::to_string(o.relative_scene_distance)
            : "matched to the model step (" + std::to_string(1000.0 * impl_->model_step) + " mm)")
    << ", scene normals from " << o.normal_neighbors << " neighbours, "
    << (o.drop_support ? "table plane dropped, " : "") << "ICP "
    << (o.refine ? "on the " + std::to_string(o.refine_top) + " best poses" : "off")
    << ", one OpenCV thread";
  return s.str();
}

PpfResult PpfBaseline::locate(const DepthMap& map, const SearchRegion* region) {
  const PpfOptions& o = impl_->options;
  const SingleThread single;
  const auto start = Clock::now();
  PpfResult result;
  std::vector<cv::Vec3f> points;
  for (int v = 0; v < map.height(); v += o.pixel_stride) {
    for (int u = 0; u < map.width(); u += o.pixel_stride) {
      if (!map.valid(u, v)) continue;
      if (region) {
        const Eigen::Vector3d w = map.pointWorld(u, v);
        if (!region->contains(w)) continue;
        if (o.drop_support && w.z() < region->min.z() + o.support_margin) continue;
      }
      const Eigen::Vector3d c = map.pointCamera(u, v);
      points.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()),
                          static_cast<float>(c.z()));
    }
  }
  result.scene_points = static_cast<int>(points.size());
  if (points.size() < 50) {
    result.reason = "too few scene points (" + std::to_string(points.size()) + ")";
    result.time_ms = msSince(start);
    return result;
  }
  // OpenCV voxel-samples the scene over its bounding box with one cell count per axis, and
  // divides by each extent: a planar view (a box top at one depth) has a zero extent and
  // crashes it. Matching in a generically turned frame avoids that; the pose is turned back.
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(0.6, Eigen::Vector3d(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (cv::Vec3f& p : points) {
    const Eigen::Vector3d q = turn * Eigen::Vector3d(p[0], p[1], p[2]);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
    p = cv::Vec3f(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()));
  }
  // The scene step is relative to the scene's largest extent; OpenCV's default (0.03) makes
  // cells of a centimetre over a whole V-area, far coarser than the model's. Matching the
  // model's absolute step keeps the two samplings alike, as PPF assumes.
  double scene_distance = o.relative_scene_distance;
  if (scene_distance <= 0) {
    scene_distance = std::clamp(impl_->model_step / (hi - lo).maxCoeff(), 0.005, 0.5);
  }
  const cv::Mat cloud(static_cast<int>(points.size()), 3, CV_32F, points.data());
  cv::Mat scene;
  cv::ppf_match_3d::computeNormalsPC3d(cloud, scene, o.normal_neighbors, true,
                                       cv::Vec3f(0.0f, 0.0f, 0.0f));
  std::vector<cv::ppf_match_3d::Pose3DPtr> poses;
  impl_->detector->match(scene, poses, o.relative_scene_sample_step, scene_distance);
  if (poses.empty()) {
    result.reason = "no pose";
    result.time_ms = msSince(start);
    return result;
  }
  // OpenCV's own clustering is switched off (thresholds ~0, see the constructor): it averages
  // quaternions without aligning their signs or renormalising (opencv_contrib #3223), which
  // turns a cluster of good poses into a wrong rotation. Clustering as Drost et al. describe
  // it: greedily, in vote order, then a vote-weighted mean over sign-aligned quaternions.
  std::vector<Cluster> clusters =
      clusterPoses(poses, impl_->cluster_distance, impl_->cluster_angle);
  std::vector<Cluster> top(
      clusters.begin(),
      clusters.begin() + std::min<size_t>(clusters.size(), std::max(1, o.refine_top)));
  Cluster best = top.front();
  if (o.refine) {
    // OpenCV 4.6's ICP (cv::ppf_match_3d::ICP) diverges or finds no correspondences on these
    // clouds (metre units, planar faces; see the report), so the refinement is a plain
    // point-to-plane ICP: the model points the sensor can see at the pose, nearest scene
    // points (FLANN k-d tree), pairs farther than a shrinking gate dropped.
    const cv::Mat scene_points = scene.colRange(0, 3).clone();
    cv::flann::Index index(scene_points, cv::flann::KDTreeIndexParams(1));
    double best_residual = std::numeric_limits<double>::infinity();
    int best_inliers = 0;
    Cluster chosen = best;
    for (const Cluster& c : top) {
      Pose pose = c.pose;
      double residual = std::numeric_limits<double>::infinity();
      int inliers = 0;
      // The gate starts at the clustering distance (PPF's poses are that coarse) and shrinks
      // slowly: a gate below the initial error keeps only the faces the error slides along.
      double gate = std::max(impl_->cluster_distance, 3.0 * impl_->model_step);
      for (int iteration = 0; iteration < o.icp_iterations; ++iteration) {
        std::vector<float> query;
        std::vector<Eigen::Vector3d> model_points;
        for (int i = 0; i < impl_->model_sampled.rows; ++i) {
          const float* row = impl_->model_sampled.ptr<float>(i);
          const Eigen::Vector3d p = pose * Eigen::Vector3d(row[0], row[1], row[2]);
          const Eigen::Vector3d n = pose.linear() * Eigen::Vector3d(row[3], row[4], row[5]);
          if (n.dot(-p) <= 0) continue;  // facing away from the sensor
          model_points.push_back(p);
          query.insert(query.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()),
                                     static_cast<float>(p.z())});
        }
        if (model_points.size() < 6) break;
        const cv::Mat queries(static_cast<int>(model_points.size()), 3, CV_32F, query.data());
        cv::Mat indices, distances;
        index.knnSearch(queries, indices, distances, 1, cv::flann::SearchParams(32));
        // Linearised about the points' centroid (rotating about the optical centre, half a
        // metre away, is ill-conditioned), damped so that a view of one plane cannot slide off.
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        for (const Eigen::Vector3d& p : model_points) centre += p;
        centre /= static_cast<double>(model_points.size());
        Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
        Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
        double sum_sq = 0.0;
        int pairs = 0;
        for (size_t i = 0; i < model_points.size(); ++i) {
          if (distances.at<float>(static_cast<int>(i), 0) > gate * gate) continue;
          const float* q = scene.ptr<float>(indices.at<int>(static_cast<int>(i), 0));
          const Eigen::Vector3d target(q[0], q[1], q[2]), normal(q[3], q[4], q[5]);
          if (normal.squaredNorm() < 0.5) continue;
          const double r = normal.dot(target - model_points[i]);
          Eigen::Matrix<double, 6, 1> row;
          row << (model_points[i] - centre).cross(normal), normal;
          ata += row * row.transpose();
          atb += row * r;
          sum_sq += r * r;
          ++pairs;
        }
        if (pairs < 12) break;
        residual = std::sqrt(sum_sq / pairs);
        inliers = pairs;
        const double damping = 1e-3 * ata.trace() / 6.0 + 1e-12;
        ata.diagonal().array() += damping;
        const Eigen::Matrix<double, 6, 1> x = ata.ldlt().solve(atb);
        if (!x.allFinite()) break;
        Pose step = Pose::Identity();
        const double angle = x.head<3>().norm();
        if (angle > 1e-12) step.linear() = Eigen::AngleAxisd(angle, x.head<3>() / angle).matrix();
        step.translation() = centre + x.tail<3>() - step.linear() * centre;
        pose = step * pose;
        gate = std::max(1.5 * impl_->model_step, 0.85 * gate);
        if (x.tail<3>().norm() < 1e-6 && angle < 1e-5) break;
      }
      const Pose moved = c.pose.inverse() * pose;
      // A refinement that wanders off (more than a quarter of the diameter or 30 degrees) has
      // locked onto something else.
      if (!std::isfinite(residual) || moved.translation().norm() > 2.5 * impl_->cluster_distance ||
          Eigen::AngleAxisd(moved.linear()).angle() > M_PI / 6) {
        continue;
      }
      // The pose that brings most visible model points onto the scene wins (a small residual
      // over a few points says little).
      if (inliers > best_inliers) {
        best_inliers = inliers;
        best_residual = residual;
        chosen = c;
        chosen.pose = pose;
      }
    }
    best = chosen;
    result.icp_residual = std::isfinite(best_residual) ? best_residual : -1.0;
  }
  result.found = true;
  result.votes = best.votes;
  Pose unturn = Pose::Identity();
  unturn.linear() = turn.transpose();
  result.model_in_camera = unturn * best.pose;
  result.model_in_world = map.camera().pose * result.model_in_camera;
  result.time_ms = msSince(start);
  return result;
}

}  // namespace handey
