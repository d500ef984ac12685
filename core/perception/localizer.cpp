#include "core/perception/localizer.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/geometry/placements.hpp"
#include "core/geometry/symmetry.hpp"

namespace handey {

// The model data the search needs, derived once from the polyhedron.
struct Localizer::Prepared {
  struct ModelEdge {
    Eigen::Vector3d p0, dir;  // unit direction
    double length = 0.0;
    Eigen::Vector3d normal_a, normal_b;  // outward normals of the two faces
    bool convex = true;
  };
  // An ordered pair of non-parallel model edges and its invariants.
  struct EdgePair {
    int i = -1, j = -1;
    double angle = 0.0;      // between the lines, in [0, pi/2]
    double dot = 0.0;        // dir_i . dir_j
    double distance = 0;     // between the infinite lines
    Eigen::Vector3d ci, cj;  // closest points on line i and line j
  };
  struct Sample {
    Eigen::Vector3d point;
    int face = -1;
    double border = 0.0;  // distance to the face's outline (holes included)
  };
  std::vector<ModelEdge> edges;
  // Points along each model edge (about 40 per model diameter), for checking that the
  // outline and creases a hypothesis predicts are seen in the map.
  struct EdgeSample {
    Eigen::Vector3d point;
    int edge = -1;
  };
  std::vector<EdgeSample> edge_samples;
  std::vector<EdgePair> pairs;  // sorted by angle
  // Ordered pairs of parallel, distinct edges: the rotation is pinned by the common direction
  // and the perpendicular from line i to line j; the position along them is not.
  struct ParallelPair {
    int i = -1, j = -1;
    double distance = 0.0;
    Eigen::Vector3d perpendicular;  // unit, from line i to line j
    bool same_direction = true;     // dir_i . dir_j > 0
  };
  std::vector<ParallelPair> parallel_pairs;  // sorted by distance
  std::vector<Sample> samples;
  std::vector<Eigen::Vector3d> face_normals;
  std::vector<Eigen::Vector3d> face_points;  // a point on each face's plane
  std::vector<std::vector<Eigen::Vector3i>> face_triangles;
  std::vector<Eigen::Vector3d> vertices;
  // The ways the part can lie on the table: rotation of its frame and the height of the frame
  // above the table (for parts resting on the table, pose = yaw x placement).
  struct Placement {
    Eigen::Matrix3d rotation;
    double lift = 0.0;
  };
  std::vector<Placement> placements;
  // Half turns about the principal axes through the centre of mass (model frame).
  std::vector<Pose> flips;
  std::vector<std::pair<int, int>> edge_faces;  // the two faces of each edge
  double diameter = 0.0;
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();
};

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPi = 3.14159265358979323846;
constexpr double kMinPairAngle = 0.26;  // 15 degrees: flatter pairs do not pin the translation
// Refined poses scoring within this of the best contend with it on the evidence, and one
// replaces it when it explains the map better by this (pixels, see pixelEvidence).
constexpr double kContenderMargin = 0.1;
constexpr double kEvidenceMargin = 3.0;

struct LineClosest {
  Eigen::Vector3d c1, c2;
  double distance = 0.0;
};
// Closest points of two non-parallel infinite lines p + s u.
LineClosest closestPoints(const Eigen::Vector3d& p1, const Eigen::Vector3d& u1,
                          const Eigen::Vector3d& p2, const Eigen::Vector3d& u2) {
  const Eigen::Vector3d w = p1 - p2;
  const double b = u1.dot(u2), d = u1.dot(w), e = u2.dot(w);
  const double den = std::max(1.0 - b * b, 1e-12);
  const double s = (b * e - d) / den, t = (e - b * d) / den;
  LineClosest out;
  out.c1 = p1 + s * u1;
  out.c2 = p2 + t * u2;
  out.distance = (out.c1 - out.c2).norm();
  return out;
}

double segmentDistance(const Segment3& a, const Segment3& b) {
  // Sampled: exact enough for a pruning bound.
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= 8; ++k) {
    const Eigen::Vector3d p = a.p0 + (a.p1 - a.p0) * (k / 8.0);
    const Eigen::Vector3d d = b.p1 - b.p0;
    const double t = std::clamp((p - b.p0).dot(d) / std::max(d.squaredNorm(), 1e-18), 0.0, 1.0);
    best = std::min(best, (p - (b.p0 + t * d)).norm());
  }
  return best;
}

Eigen::Matrix3d rotationFromPairs(const Eigen::Vector3d& x1, const Eigen::Vector3d& x2,
                                  const Eigen::Vector3d& y1, const Eigen::Vector3d& y2) {
  // Least-squares rotation taking x1 -> y1, x2 -> y2 (and their cross products).
  Eigen::Matrix3d h = y1 * x1.transpose() + y2 * x2.transpose() +
                      y1.cross(y2).normalized() * x1.cross(x2).normalized().transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

struct Candidate {
  Pose pose;  // model in camera
  double support = 0.0;
  std::vector<SegmentMatch> matches;
};

}  // namespace

Localizer::Localizer(PolyhedronPtr model) : model_(std::move(model)) {
  HANDEY_REQUIRE(model_ != nullptr, "no part model given");
  HANDEY_THROW_UNLESS(!model_->triangles().empty(), model_->source(), "model",
                      "the part model has no triangles");
  symmetries_ = symmetryTransforms(*model_);
  auto prepared = std::make_shared<Prepared>();
  const Polyhedron& m = *model_;
  prepared->diameter = m.bounds().diagonal().norm();
  prepared->center_of_mass = m.isClosed() ? m.centerOfMass() : m.bounds().center();
  prepared->vertices = m.vertices();
  for (const Face& f : m.faces()) {
    prepared->face_normals.push_back(f.normal);
    prepared->face_points.push_back(f.centroid);
    std::vector<Eigen::Vector3i> tris;
    for (int t : f.triangles) tris.push_back(m.triangles()[t]);
    prepared->face_triangles.push_back(std::move(tris));
  }
  for (const Edge& e : m.edges()) {
    Prepared::ModelEdge me;
    me.p0 = e.p0;
    me.length = e.length();
    me.dir = (e.p1 - e.p0) / std::max(me.length, 1e-12);
    me.normal_a = m.faces()[e.face_a].normal;
    me.normal_b = m.faces()[e.face_b].normal;
    me.convex = e.convex;
    prepared->edges.push_back(me);
    prepared->edge_faces.push_back({e.face_a, e.face_b});
  }
  const auto& edges = prepared->edges;
  const double edge_spacing = std::max(1.5e-3, prepared->diameter / 40.0);
  for (size_t e = 0; e < edges.size(); ++e) {
    const int n = std::max(2, static_cast<int>(edges[e].length / edge_spacing));
    // Not the very ends: corners are where segments stop short.
    for (int k = 0; k < n; ++k) {
      const double t = 0.1 + 0.8 * (k + 0.5) / n;
      prepared->edge_samples.push_back(
          {edges[e].p0 + t * edges[e].length * edges[e].dir, static_cast<int>(e)});
    }
  }
  for (size_t i = 0; i < edges.size(); ++i) {
    for (size_t j = 0; j < edges.size(); ++j) {
      if (i == j) continue;
      const double dot = edges[i].dir.dot(edges[j].dir);
      const double angle = std::acos(std::min(1.0, std::abs(dot)));
      if (angle < 1e-3) {
        const Eigen::Vector3d off = edges[j].p0 - edges[i].p0;
        const Eigen::Vector3d perp = off - off.dot(edges[i].dir) * edges[i].dir;
        if (perp.norm() > 1e-4 * prepared->diameter) {
          prepared->parallel_pairs.push_back(
              {static_cast<int>(i), static_cast<int>(j), perp.norm(), perp.normalized(), dot > 0});
        }
        continue;
      }
      if (angle < kMinPairAngle) continue;
      const LineClosest c = closestPoints(edges[i].p0, edges[i].dir, edges[j].p0, edges[j].dir);
      prepared->pairs.push_back(
          {static_cast<int>(i), static_cast<int>(j), angle, dot, c.distance, c.c1, c.c2});
    }
  }
  std::sort(prepared->parallel_pairs.begin(), prepared->parallel_pairs.end(),
            [](const Prepared::ParallelPair& a, const Prepared::ParallelPair& b) {
              return a.distance < b.distance;
            });
  std::sort(
      prepared->pairs.begin(), prepared->pairs.end(),
      [](const Prepared::EdgePair& a, const Prepared::EdgePair& b) { return a.angle < b.angle; });
  // Surface samples on a grid in each face, about 4000 over the whole model.
  const double spacing = std::max(1.5e-3, std::sqrt(m.surfaceArea() / 4000.0));
  for (const Face& f : m.faces()) {
    const Eigen::Vector3d n = f.normal;
    const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    for (int t : f.triangles) {
      const Eigen::Vector3i tri = m.triangles()[t];
      Eigen::Vector2d q[3];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d d = m.vertices()[tri[k]] - f.centroid;
        q[k] = {d.dot(e1), d.dot(e2)};
      }
      const Eigen::Vector2d lo = q[0].cwiseMin(q[1]).cwiseMin(q[2]);
      const Eigen::Vector2d hi = q[0].cwiseMax(q[1]).cwiseMax(q[2]);
      const double area2 =
          (q[1] - q[0]).x() * (q[2] - q[0]).y() - (q[1] - q[0]).y() * (q[2] - q[0]).x();
      if (std::abs(area2) < 1e-18) continue;
      for (double a = std::ceil(lo.x() / spacing - 0.5) + 0.5; a * spacing <= hi.x(); a += 1.0) {
        for (double b = std::ceil(lo.y() / spacing - 0.5) + 0.5; b * spacing <= hi.y(); b += 1.0) {
          const Eigen::Vector2d p(a * spacing, b * spacing);
          double w[3];
          for (int k = 0; k < 3; ++k) {
            const Eigen::Vector2d& s0 = q[(k + 1) % 3];
            const Eigen::Vector2d& s1 = q[(k + 2) % 3];
            w[k] = ((s1 - s0).x() * (p - s0).y() - (s1 - s0).y() * (p - s0).x()) / area2;
          }
          if (w[0] < 0 || w[1] < 0 || w[2] < 0) continue;
          const Eigen::Vector3d point = f.centroid + p.x() * e1 + p.y() * e2;
          double border = std::numeric_limits<double>::infinity();
          for (const Loop& loop : f.outline) {
            for (size_t k = 0; k < loop.size(); ++k) {
              const Eigen::Vector3d& s0 = loop[k];
              const Eigen::Vector3d& s1 = loop[(k + 1) % loop.size()];
              const Eigen::Vector3d d = s1 - s0;
              const double t =
                  std::clamp((point - s0).dot(d) / std::max(d.squaredNorm(), 1e-18), 0.0, 1.0);
              border = std::min(border, (point - (s0 + t * d)).norm());
            }
          }
          prepared->samples.push_back({point, f.index, border});
        }
      }
    }
  }
  {
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3d& v : m.vertices()) {
      const Eigen::Vector3d d = v - prepared->center_of_mass;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(cov);
    // About the centre of mass and about the centre of the bounding box: a half turn that
    // swaps a part's ends keeps its outline in place about the latter.
    const Eigen::Vector3d box_centre = m.bounds().center();
    for (const Eigen::Vector3d& c : {prepared->center_of_mass, box_centre}) {
      for (int k = 0; k < 3; ++k) {
        Pose flip = Pose::Identity();
        flip.linear() = Eigen::AngleAxisd(kPi, pca.eigenvectors().col(k)).toRotationMatrix();
        flip.translation() = c - flip.linear() * c;
        prepared->flips.push_back(flip);
      }
      if ((box_centre - prepared->center_of_mass).norm() < 1e-4) break;
    }
  }
  if (m.isClosed()) {
    try {
      for (const Placement& p : placementsByHullFace(m, 1e-3)) {
        const Eigen::Matrix3d rotation = downRotation(p);
        prepared->placements.push_back({rotation, restingLift(m, rotation)});
      }
    } catch (const InputError&) {
      // No placements (an open or degenerate model): resting hypotheses are not generated.
    }
  }
  prepared_ = prepared;
}

namespace {

// Per-hypothesis evaluation against the observed map.
struct Evaluation {
  double score = -1.0;
  int predicted = 0, explained = 0, violated = 0, occluded = 0, missing = 0, continued = 0;
  int outline = 0;  // outline pixels where the map past the outline could be checked
  int edge_considered = 0, edge_supported = 0;
};

// The ray (x, y, 1) of each pixel of a camera in its optical frame, and its length: computed
// once rather than at every pixel of every hypothesis (by the same operations: the same values).
struct PixelRays {
  int width = 0, height = 0;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  std::vector<double> x, y, length;
};

// The rays of the camera, kept per thread for the next map of the same camera (a fresh table
// of a few megabytes per call costs more in page faults than it saves). Shared: a context
// holding the rays of one camera keeps them when the thread goes on to another.
std::shared_ptr<const PixelRays> pixelRays(const CameraModel& cam) {
  thread_local std::shared_ptr<const PixelRays> cached;
  if (cached && cached->width == cam.width && cached->height == cam.height &&
      cached->fx == cam.fx && cached->fy == cam.fy && cached->cx == cam.cx &&
      cached->cy == cam.cy) {
    return cached;
  }
  auto rays = std::make_shared<PixelRays>();
  rays->width = cam.width;
  rays->height = cam.height;
  rays->fx = cam.fx;
  rays->fy = cam.fy;
  rays->cx = cam.cx;
  rays->cy = cam.cy;
  rays->x.resize(static_cast<size_t>(cam.width));
  rays->y.resize(static_cast<size_t>(cam.height));
  rays->length.resize(static_cast<size_t>(cam.width) * cam.height);
  for (int u = 0; u < cam.width; ++u) rays->x[u] = (u - cam.cx) / cam.fx;
  for (int v = 0; v < cam.height; ++v) rays->y[v] = (v - cam.cy) / cam.fy;
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      rays->length[static_cast<size_t>(v) * cam.width + u] =
          Eigen::Vector3d(rays->x[u], rays->y[v], 1.0).norm();
    }
  }
  cached = rays;
  return cached;
}

struct Context {
  const DepthMap& map;
  const LocateOptions& options;
  const Localizer::Prepared& model;
  const std::vector<Segment3>& segments;
  double depth_tol;
  double line_tol;
  const std::vector<float>* edge_distance = nullptr;  // pixels to the nearest edge pixel
  double continuation_weight = 2.0;
  double outline_weight = 2.0;
  // With a search region, its floor is the table: height above it = table_normal . p +
  // table_offset for p in the optical frame. Model surface close to the table is no evidence
  // (the table explains it as well), and edges on it are not seen (contact, no step).
  bool has_table = false;
  Eigen::Vector3d table_normal = Eigen::Vector3d::UnitZ();
  double table_offset = 0.0;
  double heightAboveTable(const Eigen::Vector3d& p_camera) const {
    return table_normal.dot(p_camera) + table_offset;
  }
  std::shared_ptr<const PixelRays> rays = nullptr;  // of the map's camera
  Eigen::Vector3d ray(int u, int v) const { return {rays->x[u], rays->y[v], 1.0}; }
  double rayLength(int u, int v) const {
    return rays->length[static_cast<size_t>(v) * rays->x.size() + u];
  }
};

Context makeContext(const DepthMap& map, const LocateOptions& options,
                    const Localizer::Prepared& model, const std::vector<Segment3>& segments,
                    const std::vector<float>* edge_distance) {
  Context ctx{map,
              options,
              model,
              segments,
              options.depth_tolerance + 3.0 * options.noise_sigma,
              options.distance_tolerance,
              edge_distance};
  if (options.use_region) {
    const Pose& camera = map.camera().pose;  // optical frame in the world
    ctx.has_table = true;
    ctx.table_normal = camera.linear().transpose() * Eigen::Vector3d::UnitZ();
    ctx.table_offset = camera.translation().z() - options.region.min.z();
  }
  ctx.rays = pixelRays(map.camera());
  return ctx;
}

// One map's edges and the distance field the hypotheses are checked on, kept per thread for
// the next map: fresh pages for each (some 7 MB at 640 x 480) cost more than filling them.
// A thread's buffers serve one locate() or verify() at a time: the localizer's parallel
// steps are isolated, so a thread waiting in one never starts another on the same thread.
struct MapBuffers {
  EdgeMap edges;
  cv::Mat mask, dist;
  std::vector<float> distance;  // pixels to the nearest edge pixel
};

MapBuffers& mapBuffers() {
  thread_local MapBuffers buffers;
  return buffers;
}

// The distance (pixels) from every pixel to the nearest jump or crease pixel of
// buffers.edges, into buffers.distance.
void edgeDistanceField(MapBuffers& buffers) {
  const EdgeMap& edges = buffers.edges;
  buffers.mask.create(edges.height, edges.width, CV_8U);
  for (int v = 0; v < edges.height; ++v) {
    auto* row = buffers.mask.ptr<uint8_t>(v);
    for (int u = 0; u < edges.width; ++u) row[u] = edges.at(u, v) == EdgeKind::None ? 255 : 0;
  }
  cv::distanceTransform(buffers.mask, buffers.dist, cv::DIST_L2, 3);
  std::vector<float>& out = buffers.distance;
  out.resize(static_cast<size_t>(edges.width) * edges.height);
  for (int v = 0; v < edges.height; ++v) {
    const float* row = buffers.dist.ptr<float>(v);
    std::copy(row, row + edges.width, out.begin() + static_cast<size_t>(v) * edges.width);
  }
}

// The model rendered at a pose: per pixel of a window around its image, the depth of the
// nearest front face along the pixel's ray and that face (a z-buffer of the model alone).
// Faces are planar, so the depth is exact: z = c / (n . (x, y, 1)) for the plane n . p = c.
struct Rendered {
  int u0 = 0, v0 = 0, w = 0, h = 0;     // window in the image
  std::vector<float> z;                 // infinity where the model is not seen
  std::vector<int16_t> face;            // -1 where the model is not seen
  std::vector<Eigen::Vector3d> normal;  // per face, in the optical frame
  std::vector<double> offset;           // per face: normal . p = offset
  int at(int u, int v) const { return (v - v0) * w + (u - u0); }
  bool inside(int u, int v) const { return u >= u0 && v >= v0 && u < u0 + w && v < v0 + h; }
};

// Depth along the ray of pixel (u, v) of the plane n . p = c (infinity when parallel).
inline double planeDepth(const CameraModel& cam, const Eigen::Vector3d& n, double c, double u,
                         double v) {
  const double denom = n.x() * (u - cam.cx) / cam.fx + n.y() * (v - cam.cy) / cam.fy + n.z();
  return std::abs(denom) < 1e-12 ? std::numeric_limits<double>::infinity() : c / denom;
}

// Renders the model at the pose; `margin` pixels are added around its image (for looking just
// outside its outline). Returns false when the model is behind the camera or out of view.
bool renderModel(const Context& ctx, const Pose& pose, Rendered& out, int margin) {
  const CameraModel& cam = ctx.map.camera();
  const auto& m = ctx.model;
  const size_t nv = m.vertices.size();
  thread_local std::vector<Eigen::Vector2d> uv;
  uv.resize(nv);
  double umin = std::numeric_limits<double>::infinity(), vmin = umin, umax = -umin, vmax = -umin;
  for (size_t k = 0; k < nv; ++k) {
    const Eigen::Vector3d p = pose * m.vertices[k];
    if (p.z() <= 1e-3) return false;
    uv[k] = {cam.fx * p.x() / p.z() + cam.cx, cam.fy * p.y() / p.z() + cam.cy};
    umin = std::min(umin, uv[k].x());
    umax = std::max(umax, uv[k].x());
    vmin = std::min(vmin, uv[k].y());
    vmax = std::max(vmax, uv[k].y());
  }
  out.u0 = std::max(0, static_cast<int>(std::floor(umin)) - margin);
  out.v0 = std::max(0, static_cast<int>(std::floor(vmin)) - margin);
  const int u1 = std::min(cam.width - 1, static_cast<int>(std::ceil(umax)) + margin);
  const int v1 = std::min(cam.height - 1, static_cast<int>(std::ceil(vmax)) + margin);
  out.w = u1 - out.u0 + 1;
  out.h = v1 - out.v0 + 1;
  if (out.w <= 0 || out.h <= 0) {
    out.w = out.h = 0;
    return false;
  }
  const size_t cells = static_cast<size_t>(out.w) * out.h;
  out.z.assign(cells, std::numeric_limits<float>::infinity());
  out.face.assign(cells, -1);
  const size_t nf = m.face_normals.size();
  out.normal.resize(nf);
  out.offset.resize(nf);
  const Eigen::Matrix3d r = pose.linear();
  // planeDepth's column term n.x (u - cx) / fx of the face being drawn, per column of the
  // window: computed once per column rather than once per pixel.
  thread_local std::vector<double> column_term;
  for (size_t f = 0; f < nf; ++f) {
    out.normal[f] = r * m.face_normals[f];
    out.offset[f] = out.normal[f].dot(pose * m.face_points[f]);
    // Back faces (the camera behind the plane) are hidden by the front ones of a closed solid.
    if (out.offset[f] >= 0.0) continue;
    const Eigen::Vector3d& n = out.normal[f];
    const double c = out.offset[f];
    column_term.resize(static_cast<size_t>(out.w));
    for (int u = out.u0; u <= u1; ++u) {
      column_term[static_cast<size_t>(u - out.u0)] = n.x() * (u - cam.cx) / cam.fx;
    }
    for (const Eigen::Vector3i& t : m.face_triangles[f]) {
      const Eigen::Vector2d& a = uv[t[0]];
      const Eigen::Vector2d& b = uv[t[1]];
      const Eigen::Vector2d& cc = uv[t[2]];
      const double area = (b - a).x() * (cc - a).y() - (b - a).y() * (cc - a).x();
      if (std::abs(area) < 1e-12) continue;
      const double sign = area > 0 ? 1.0 : -1.0;
      const int tu0 =
          std::max(out.u0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), cc.x()}))));
      const int tu1 = std::min(u1, static_cast<int>(std::floor(std::max({a.x(), b.x(), cc.x()}))));
      const int tv0 =
          std::max(out.v0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), cc.y()}))));
      const int tv1 = std::min(v1, static_cast<int>(std::floor(std::max({a.y(), b.y(), cc.y()}))));
      // The edge functions e = sign ((q1 - q0).x (v - q0.y) - (q1 - q0).y (u - q0.x)) of the
      // edges a-b, b-c and c-a, rounded as they are when written out per pixel. Each is
      // monotonic in u (every rounding step is), so the pixels of a row where all three are
      // >= 0 are one run: its ends are estimated from the lines' crossings with the row and
      // settled with the exact test, and the run is filled without testing each pixel.
      struct EdgeFunction {
        double dx, dy, x0, y0;
        bool increasing;  // in u
        double run;       // du / dv along the edge, for the estimate
      };
      EdgeFunction ef[3];
      {
        const Eigen::Vector2d* from[3] = {&a, &b, &cc};
        const Eigen::Vector2d* to[3] = {&b, &cc, &a};
        for (int k = 0; k < 3; ++k) {
          const Eigen::Vector2d& q0 = *from[k];
          const Eigen::Vector2d& q1 = *to[k];
          const double dx = (q1 - q0).x(), dy = (q1 - q0).y();
          ef[k] = {dx, dy, q0.x(), q0.y(), sign * dy < 0, dy != 0.0 ? dx / dy : 0.0};
        }
      }
      for (int v = tv0; v <= tv1; ++v) {
        int lo = tu0, hi = tu1;
        for (int k = 0; k < 3 && lo <= hi; ++k) {
          const EdgeFunction& e = ef[k];
          const double row = e.dx * (v - e.y0);
          auto inside = [&](int u) { return !(sign * (row - e.dy * (u - e.x0)) < 0); };
          if (e.dy == 0.0) {
            if (!inside(lo)) hi = lo - 1;
            continue;
          }
          // The estimate is clamped before its conversion (a steep edge crosses far away, a
          // nearly level one may give no number).
          double cross = e.x0 + e.run * (v - e.y0);
          if (!(cross >= lo - 1.0)) cross = lo - 1.0;
          if (cross > hi + 1.0) cross = hi + 1.0;
          if (e.increasing) {
            if (inside(lo)) continue;  // the whole run is inside this edge
            int start = std::clamp(static_cast<int>(std::ceil(cross)), lo + 1, hi + 1);
            while (start > lo + 1 && inside(start - 1)) --start;
            while (start <= hi && !inside(start)) ++start;
            lo = start;
          } else {
            if (inside(hi)) continue;
            int end = std::clamp(static_cast<int>(std::floor(cross)), lo - 1, hi - 1);
            while (end < hi - 1 && inside(end + 1)) ++end;
            while (end >= lo && !inside(end)) --end;
            hi = end;
          }
        }
        if (lo > hi) continue;
        // planeDepth, its row term hoisted and its column term looked up.
        const double row_term = n.y() * (v - cam.cy) / cam.fy;
        float* zrow = out.z.data() + out.at(lo, v);
        int16_t* frow = out.face.data() + out.at(lo, v);
        const double* crow = column_term.data() + (lo - out.u0);
        for (int i = 0; i <= hi - lo; ++i) {
          const double denom = crow[i] + row_term + n.z();
          const double z =
              std::abs(denom) < 1e-12 ? std::numeric_limits<double>::infinity() : c / denom;
          if (z > 1e-3 && z < zrow[i]) {
            zrow[i] = static_cast<float>(z);
            frow[i] = static_cast<int16_t>(f);
          }
        }
      }
    }
  }
  return true;
}

// A model pixel whose depth agrees with the map (for refinement): the pixel, the predicted
// depth, the face, and whether the pixel is inside its face (not on a face border).
struct Projected {
  int pixel;
  double z;
  int face;
  bool interior;
};

struct Scratch {
  Rendered render;
};

// Runs body(k, scratch) for k in [0, n) on the threads of the task pool, each call with a
// scratch of its thread. The calls must be independent: each writes only its own results,
// so what they compute does not depend on which thread runs which or in what order.
// Isolated: a thread waiting for the others takes none of a caller's other tasks (another
// locate() on this thread would reuse the buffers this one holds, see mapBuffers).
template <typename Body>
void forEachIndependent(size_t n, const Body& body) {
  tbb::this_task_arena::isolate([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1),
                      [&](const tbb::blocked_range<size_t>& r) {
                        thread_local Scratch scratch;
                        for (size_t k = r.begin(); k != r.end(); ++k) body(k, scratch);
                      });
  });
}

Evaluation evaluate(const Context& ctx, const Pose& pose, Scratch& scratch,
                    std::vector<Projected>* explained_out = nullptr, int stride = 1) {
  Evaluation ev;
  Rendered& rd = scratch.render;
  const int margin = 3;
  if (!renderModel(ctx, pose, rd, margin)) return ev;
  const CameraModel& cam = ctx.map.camera();
  const auto& depth = ctx.map.data();
  // Agreement is graded: a pixel counts fully when the observed depth is on the predicted
  // surface, less as it departs, nothing beyond the fine tolerance (0.5 mm + 2 sigma).
  const double fine = 5e-4 + 2.0 * ctx.options.noise_sigma;
  double agreement = 0.0;
  const double near_table = fine;
  const int pixel_stride = stride >= 4 ? 2 : 1;
  const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
  for (int v = rd.v0; v < rd.v0 + rd.h; v += pixel_stride) {
    for (int u = rd.u0; u < rd.u0 + rd.w; u += pixel_stride) {
      const int k = rd.at(u, v);
      const int f = rd.face[k];
      if (f < 0) continue;
      const Eigen::Vector3d ray = ctx.ray(u, v);
      const Eigen::Vector3d& n = rd.normal[f];
      // Beyond the sensor's 80 degrees from the normal there is no return to expect.
      const double facing = -n.dot(ray) / ctx.rayLength(u, v);
      if (facing < 0.17) continue;
      const double z = rd.z[k];
      const int pixel = v * cam.width + u;
      const double d = depth[pixel];
      // Near the table (within the fine tolerance of it) the table itself explains the depth
      // whatever the pose: such a pixel says nothing unless something nearer covers it (the
      // model would be hidden there). A face higher than that (the top of an 8 mm plate under
      // 2 mm noise) is graded as any other: where the sensor sees the table instead, its
      // agreement is nothing.
      if (ctx.has_table && ctx.heightAboveTable(ray * z) < near_table &&
          (d <= 0.0 || d >= z - ctx.depth_tol)) {
        continue;
      }
      ++ev.predicted;
      if (d <= 0.0) {
        ++ev.missing;
      } else if (std::abs(d - z) <= ctx.depth_tol) {
        ++ev.explained;
        const double e = std::abs(d - z) / fine;
        if (e < 1.0) agreement += 1.0 - e * e;
        if (explained_out) {
          bool interior = true;
          for (int j = 0; j < 4 && interior; ++j) {
            const int uu = u + 2 * du[j], vv = v + 2 * dv[j];
            interior = rd.inside(uu, vv) && rd.face[rd.at(uu, vv)] == f;
          }
          explained_out->push_back({pixel, z, f, interior});
        }
      } else if (d > z) {
        ++ev.violated;
      } else {
        ++ev.occluded;
      }
      // Where the face ends, a surface the sensor sees continuing the face past it (two pixels
      // out) says the object there is bigger than the model: past the model's outline, or over
      // the model's next face where that face would lie behind it (the model's face flush with
      // a box's, the box going on in front of the rest of the model).
      if (facing < 0.5) continue;
      // A face seen edge-on gives no return: past the outline as far as the sensor goes.
      auto seen = [&](int uu, int vv) {
        const int g = rd.face[rd.at(uu, vv)];
        if (g < 0) return false;
        return -rd.normal[g].dot(ctx.ray(uu, vv)) / ctx.rayLength(uu, vv) >= 0.17;
      };
      bool on_outline = false;
      for (int j = 0; j < 4; ++j) {
        const int u1 = u + du[j], v1 = v + dv[j];
        if (!rd.inside(u1, v1) || rd.face[rd.at(u1, v1)] == f) continue;
        const int u2 = u + 2 * du[j], v2 = v + 2 * dv[j];
        if (!rd.inside(u2, v2)) continue;
        const int k2 = rd.at(u2, v2);
        const double d2 = depth[v2 * cam.width + u2];
        if (d2 <= 0.0) continue;
        const bool past_outline = !seen(u1, v1) && !seen(u2, v2);
        // Over the next face only for a part resting on the table: in a free search the object
        // itself may go on where the model stops (the gable of a carton fitted with a box).
        const bool over_next_face = ctx.options.resting_on_support && seen(u1, v1) &&
                                    rd.face[k2] >= 0 && rd.face[k2] != f &&
                                    d2 < rd.z[k2] - ctx.depth_tol;
        if (!past_outline && !over_next_face) continue;
        on_outline = true;
        const double z2 = planeDepth(cam, n, rd.offset[f], u2, v2);
        if (std::abs(d2 - z2) <= fine) {
          ++ev.continued;
          break;
        }
      }
      if (on_outline) ++ev.outline;
    }
  }
  stride = pixel_stride * pixel_stride;
  if (ev.predicted * stride < 20) return ev;
  // Hidden samples count half: a real occluder excuses what it hides, but a hypothesis
  // tucked under an occluder must not score as well as one that explains what is seen.
  const double denom = std::max<double>(
      ev.explained + ev.violated + ev.continued + 0.5 * ev.missing + 0.5 * ev.occluded,
      0.25 * ev.predicted);
  ev.score = (agreement - 2.0 * ev.violated - ctx.continuation_weight * ev.continued) / denom;
  // Seen along much of the outline, a surface that goes on past it is a bigger object that
  // the model's pose merely fits into (a part sunk into a box, its face flush with the top).
  if (ev.outline * stride >= 8) {
    const double along = static_cast<double>(ev.continued) / ev.outline;
    ev.score *= std::max(0.0, 1.0 - ctx.outline_weight * along);
  }
  // The outline and creases the pose predicts must be seen as edges in the map wherever
  // nothing hides them: a part sunk into a bigger box, its top flush with the box's, explains
  // every depth it predicts but none of its edges.
  if (ctx.edge_distance != nullptr && !ctx.edge_distance->empty()) {
    const CameraModel& cam = ctx.map.camera();
    const Eigen::Vector3d view = (pose * ctx.model.center_of_mass).normalized();
    thread_local std::vector<char> edge_seen;
    edge_seen.assign(ctx.model.edges.size(), 0);
    for (size_t e = 0; e < ctx.model.edges.size(); ++e) {
      const bool fa = (pose.linear() * ctx.model.edges[e].normal_a).dot(view) < -0.05;
      const bool fb = (pose.linear() * ctx.model.edges[e].normal_b).dot(view) < -0.05;
      edge_seen[e] = fa || fb;
    }
    const double max_px = 2.5;
    for (size_t k = 0; k < ctx.model.edge_samples.size(); k += static_cast<size_t>(stride)) {
      const auto& es = ctx.model.edge_samples[k];
      if (!edge_seen[es.edge]) continue;
      const Eigen::Vector3d p = pose * es.point;
      if (p.z() <= 1e-3) continue;
      if (ctx.has_table && ctx.heightAboveTable(p) < 0.004) continue;  // on the table
      const int u = static_cast<int>(std::lround(cam.fx * p.x() / p.z() + cam.cx));
      const int v = static_cast<int>(std::lround(cam.fy * p.y() / p.z() + cam.cy));
      if (u < 0 || v < 0 || u >= cam.width || v >= cam.height) continue;
      const int pixel = v * cam.width + u;
      const double d = depth[pixel];
      if (d > 0.0 && d < p.z() - ctx.depth_tol) continue;  // hidden by something nearer
      ++ev.edge_considered;
      if ((*ctx.edge_distance)[pixel] <= max_px) ++ev.edge_supported;
    }
    if (ev.edge_considered * stride >= 6) {
      const double seen = static_cast<double>(ev.edge_supported) / ev.edge_considered;
      ev.score *= 0.25 + 0.75 * seen;
    } else {
      ev.score *= 0.6;  // too little of the outline in view to tell
    }
  }
  return ev;
}

// The segment lies along the model edge at the pose (both end points within the line
// tolerance of the edge, inside its extent); returns the summed distance, or -1.
double onEdge(const Context& ctx, const Pose& camera_to_model, const Segment3& seg, int edge) {
  const auto& me = ctx.model.edges[edge];
  double err = 0.0;
  for (const Eigen::Vector3d* p : {&seg.p0, &seg.p1}) {
    const Eigen::Vector3d rel = camera_to_model * *p - me.p0;
    const double along = rel.dot(me.dir);
    const double perp = (rel - along * me.dir).norm();
    if (perp > ctx.line_tol || along < -ctx.line_tol || along > me.length + ctx.line_tol)
      return -1.0;
    err += perp;
  }
  return err;
}

// Scene segments that lie on model edges at the pose: matches and supported length.
double edgeSupport(const Context& ctx, const Pose& pose, std::vector<SegmentMatch>* matches) {
  const auto& medges = ctx.model.edges;
  const Pose inverse = pose.inverse();
  const Eigen::Vector3d view = (pose * ctx.model.center_of_mass).normalized();
  const double cos_tol = std::cos(ctx.options.angle_tolerance);
  // Which faces the sensor sees decides which edges can show as creases.
  thread_local std::vector<char> face_front;
  face_front.resize(ctx.model.face_normals.size());
  for (size_t f = 0; f < face_front.size(); ++f)
    face_front[f] = (pose.linear() * ctx.model.face_normals[f]).dot(view) < 0.0;
  thread_local std::vector<char> on_table;
  on_table.assign(medges.size(), 0);
  if (ctx.has_table) {
    for (size_t e = 0; e < medges.size(); ++e) {
      const Eigen::Vector3d a = pose * medges[e].p0;
      const Eigen::Vector3d b = pose * (medges[e].p0 + medges[e].length * medges[e].dir);
      on_table[e] = ctx.heightAboveTable(a) < 0.004 && ctx.heightAboveTable(b) < 0.004;
    }
  }
  double support = 0.0;
  for (size_t s = 0; s < ctx.segments.size(); ++s) {
    const Segment3& seg = ctx.segments[s];
    const Eigen::Vector3d d = inverse.linear() * seg.direction();
    int best = -1;
    double best_err = std::numeric_limits<double>::infinity();
    for (size_t e = 0; e < medges.size(); ++e) {
      const auto& me = medges[e];
      if (std::abs(me.dir.dot(d)) < cos_tol) continue;
      const bool fa = face_front[ctx.model.edge_faces[e].first];
      const bool fb = face_front[ctx.model.edge_faces[e].second];
      if (!fa && !fb) continue;
      // A crease needs two faces seen; on the table, the table is the second one.
      if (seg.kind == EdgeKind::Crease && !(fa && fb) && !on_table[e]) continue;
      const double err = onEdge(ctx, inverse, seg, static_cast<int>(e));
      if (err >= 0.0 && err < best_err) {
        best_err = err;
        best = static_cast<int>(e);
      }
    }
    if (best >= 0) {
      support += seg.length();
      if (matches) matches->push_back({static_cast<int>(s), best});
    }
  }
  return support;
}

// Gauss-Newton point-to-plane refinement on the explained depth samples plus point-to-line
// terms for the matched segments, Huber-weighted. The rotation is about the model's centre and
// scaled by its radius so that the six unknowns are comparable; directions the data do not
// constrain (a face seen alone leaves sliding along it free) are left where they are, not
// guessed from noise, and each step is bounded.
// `motions` (6 x m, orthonormal columns: rotation scaled by the radius, then translation, in the
// optical frame), when given, restricts the steps to their span (a part resting on the table
// slides on it and turns about the vertical).
Pose refinePose(const Context& ctx, Pose pose, Scratch& zbuf,
                const Eigen::MatrixXd* motions = nullptr) {
  const CameraModel& cam = ctx.map.camera();
  const double huber = std::max(1.5e-3, 2.0 * ctx.options.noise_sigma);
  const double radius = std::max(1e-3, 0.5 * ctx.model.diameter);
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  // Each step is kept only while it raises the hypothesis's score: the least-squares cost on
  // the current correspondences is not the score, and near a face border the two disagree.
  Pose best_pose = pose;
  double best_score = -std::numeric_limits<double>::infinity();
  for (int iter = 0; iter < 10; ++iter) {
    std::vector<Projected> explained;
    const Evaluation current = evaluate(ctx, pose, zbuf, &explained);
    if (current.score > best_score) {
      best_score = current.score;
      best_pose = pose;
    } else if (iter > 0) {
      break;
    }
    std::vector<SegmentMatch> matches;
    edgeSupport(ctx, pose, &matches);
    const Eigen::Vector3d centre = pose * ctx.model.center_of_mass;
    // Two systems: the depth samples (accurate: many points on faces) and the edges (a pixel
    // or two of bias and a degree or two of direction error). The surfaces decide every
    // direction they constrain; the edges only the rest (e.g. sliding along a face seen alone).
    Matrix6d a_s = Matrix6d::Zero(), a_e = Matrix6d::Zero();
    Vector6d g_s = Vector6d::Zero(), g_e = Vector6d::Zero();
    int rows = 0;
    auto add = [&](Matrix6d& a, Vector6d& g, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                   const Eigen::Vector3d& q, double weight) {
      const double r = n.dot(p - q);
      const double w = weight * (std::abs(r) <= huber ? 1.0 : huber / std::abs(r));
      Vector6d j;
      j << (q - centre).cross(n) / radius, n;
      a.selfadjointView<Eigen::Lower>().rankUpdate(j, w);
      g += w * j * r;
      ++rows;
    };
    // Weights are inverse variances: a depth sample has the sensor's noise; an edge point a
    // pixel or so of bias (about 1.5 mm here) and the points of one segment are far from
    // independent (its 12 points count as 2).
    const double sigma_s = std::max(ctx.options.noise_sigma, 5e-4);
    const double surface_weight = 1.0 / (sigma_s * sigma_s);
    const auto& depth = ctx.map.data();
    // Only samples on the predicted surface (fine tolerance) and away from the face borders,
    // where a pixel mixes two faces or a face and the background.
    const double fine = 5e-4 + 2.0 * ctx.options.noise_sigma;
    // Every other pixel (neighbours share their noise little, but the cost halves).
    for (size_t k = 0; k < explained.size(); k += 2) {
      const Projected& p = explained[k];
      if (!p.interior) continue;
      if (std::abs(depth[p.pixel] - p.z) > fine) continue;
      const int u = p.pixel % cam.width, v = p.pixel / cam.width;
      const Eigen::Vector3d q = cam.unproject(u, v, depth[p.pixel]);
      const Eigen::Vector3d predicted = cam.unproject(u, v, p.z);
      add(a_s, g_s, predicted, pose.linear() * ctx.model.face_normals[p.face], q, surface_weight);
    }
    // Edge points: across the edge in the image only (normal to the edge and the viewing ray);
    // the depth of an edge pixel is that of a mixed or grazing return.
    for (const SegmentMatch& m : matches) {
      const Segment3& seg = ctx.segments[m.segment];
      const auto& me = ctx.model.edges[m.edge];
      const Eigen::Vector3d a0 = pose * me.p0, d = pose.linear() * me.dir;
      const int n = 12;
      const double sigma_e = std::max(1.5e-3, seg.residual);
      const double edge_weight = (2.0 / n) / (sigma_e * sigma_e);
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d q = seg.p0 + (seg.p1 - seg.p0) * ((k + 0.5) / n);
        const Eigen::Vector3d closest = a0 + (q - a0).dot(d) * d;
        const Eigen::Vector3d across = d.cross(q);
        if (across.norm() < 1e-9) continue;
        add(a_e, g_e, closest, across.normalized(), q, edge_weight);
      }
    }
    if (rows < 6) break;
    const Matrix6d full = Matrix6d(a_s.selfadjointView<Eigen::Lower>()) +
                          Matrix6d(a_e.selfadjointView<Eigen::Lower>());
    const Vector6d g = g_s + g_e;
    const Eigen::MatrixXd basis = motions ? *motions : Eigen::MatrixXd(Matrix6d::Identity());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(basis.transpose() * full * basis);
    const double top = eig.eigenvalues().maxCoeff();
    if (!(top > 0.0)) break;
    const Eigen::VectorXd g_reduced = basis.transpose() * g;
    Vector6d x = Vector6d::Zero();
    for (int k = 0; k < static_cast<int>(basis.cols()); ++k) {
      const double lambda = eig.eigenvalues()(k);
      if (lambda < 1e-7 * top) continue;  // constrained by nothing
      const Eigen::VectorXd v = eig.eigenvectors().col(k);
      x -= basis * v * (v.dot(g_reduced) / lambda);
    }
    if (!x.allFinite()) break;
    // At most 1 cm and about 6 degrees per step.
    const double step = std::max(x.head<3>().norm(), x.tail<3>().norm());
    if (step > 0.01) x *= 0.01 / step;
    const Eigen::Vector3d w = x.head<3>() / radius;
    Eigen::Matrix3d dr = Eigen::Matrix3d::Identity();
    if (w.norm() > 1e-15) dr = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    Pose next = Pose::Identity();
    next.linear() = dr * pose.linear();
    next.translation() = dr * (pose.translation() - centre) + centre + x.tail<3>();
    pose = next;
    if (x.head<3>().norm() < 1e-6 && x.tail<3>().norm() < 1e-6) break;
  }
  if (evaluate(ctx, pose, zbuf).score > best_score) best_pose = pose;
  // Keep the rotation orthonormal after the updates.
  Eigen::Quaterniond q(best_pose.linear());
  best_pose.linear() = q.normalized().toRotationMatrix();
  return best_pose;
}

// Pattern search on the score itself, after refinePose: the least-squares fit on surfaces and
// edge segments stops short of what the outline shows (a pixel of the silhouette is a few
// tenths of a millimetre of slide), and near-twins of a part differ by just that. Steps of
// 1, 0.5 and 0.25 mm along the given translation axes and as many degrees-per-radius about
// the given rotation axes through the centre (optical frame).
Pose polishPose(const Context& ctx, Pose pose, Scratch& scratch, Evaluation* result,
                const std::vector<Eigen::Vector3d>& translations,
                const std::vector<Eigen::Vector3d>& rotations) {
  Evaluation best = evaluate(ctx, pose, scratch);
  const double radius = std::max(1e-3, 0.5 * ctx.model.diameter);
  const int dims = static_cast<int>(translations.size() + rotations.size());
  // From 4 mm (about 8 degrees about a small part's centre) down: the least-squares fit can
  // stop several degrees off in yaw where few faces are seen and the outline decides.
  for (double step : {4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4}) {
    for (int sweep = 0; sweep < 4; ++sweep) {
      bool improved = false;
      for (int dim = 0; dim < dims; ++dim) {
        for (double sign : {1.0, -1.0}) {
          Pose next = pose;
          const int nt = static_cast<int>(translations.size());
          if (dim < nt) {
            next.translation() += sign * step * translations[dim];
          } else {
            const Eigen::Vector3d centre = pose * ctx.model.center_of_mass;
            const Eigen::Matrix3d dr =
                Eigen::AngleAxisd(sign * step / radius, rotations[dim - nt]).toRotationMatrix();
            next.linear() = dr * pose.linear();
            next.translation() = dr * (pose.translation() - centre) + centre;
          }
          const Evaluation ev = evaluate(ctx, next, scratch);
          if (ev.score > best.score + 1e-6) {
            best = ev;
            pose = next;
            improved = true;
            break;
          }
        }
      }
      if (!improved) break;
    }
  }
  if (result) *result = best;
  return pose;
}

// A part resting on the table (options.resting_on_support) in one of its stable placements:
// the pose snapped onto the nearest placement (yaw and position on the table kept, tilt and
// height taken from the placement) when it is within max_tilt of one; false otherwise.
bool snapToPlacement(const Context& ctx, Pose& model_in_camera, double max_tilt) {
  if (!ctx.options.use_region || !ctx.options.resting_on_support) return false;
  const Pose& camera = ctx.map.camera().pose;
  const Pose world = camera * model_in_camera;
  double best_tilt = max_tilt;
  int best = -1;
  for (size_t k = 0; k < ctx.model.placements.size(); ++k) {
    const Eigen::Matrix3d m = world.linear() * ctx.model.placements[k].rotation.transpose();
    const double tilt = std::acos(std::clamp(m(2, 2), -1.0, 1.0));
    if (tilt < best_tilt) {
      best_tilt = tilt;
      best = static_cast<int>(k);
    }
  }
  if (best < 0) return false;
  const auto& placement = ctx.model.placements[best];
  const Eigen::Matrix3d m = world.linear() * placement.rotation.transpose();
  const double yaw = std::atan2(m(1, 0) - m(0, 1), m(0, 0) + m(1, 1));
  Pose snapped = Pose::Identity();
  snapped.linear() =
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * placement.rotation;
  const Eigen::Vector3d com = world * ctx.model.center_of_mass;
  const Eigen::Vector3d com_offset = snapped.linear() * ctx.model.center_of_mass;
  snapped.translation() = Eigen::Vector3d(com.x() - com_offset.x(), com.y() - com_offset.y(),
                                          ctx.options.region.min.z() + placement.lift);
  model_in_camera = camera.inverse() * snapped;
  return true;
}

// Refinement on the depth data, then the pattern search: in the table's plane and about its
// normal for a part snapped onto a stable placement, in position only otherwise.
Pose refineAndPolish(const Context& ctx, const Pose& start, Scratch& scratch, Evaluation* ev) {
  Pose pose = refinePose(ctx, start, scratch);
  const Eigen::Matrix3d to_camera = ctx.map.camera().pose.linear().transpose();
  Pose snapped = pose;
  // Up to 15 degrees, as far as hypotheses are refined at all: the free fit can tip a part a
  // dozen degrees to suit the few faces it sees (the thin leg of a bracket, seen past an
  // occluder), where the placement and the table fix the tilt.
  if (snapToPlacement(ctx, snapped, 15.0 * kPi / 180.0)) {
    const std::vector<Eigen::Vector3d> t = {to_camera.col(0), to_camera.col(1)};
    const std::vector<Eigen::Vector3d> r = {to_camera.col(2)};
    // The yaw and position are fitted again on the table: the free fit tilts a part to suit a
    // few noisy points, and the yaw taken from a tilted pose is off. The pattern search runs
    // from the refit and from the snapped pose and the better is kept: either can stop a step
    // short of what the other reaches.
    Eigen::MatrixXd table_motions = Eigen::MatrixXd::Zero(6, 3);
    table_motions.block<3, 1>(0, 0) = r[0];
    table_motions.block<3, 1>(3, 1) = t[0];
    table_motions.block<3, 1>(3, 2) = t[1];
    const Pose refit = refinePose(ctx, snapped, scratch, &table_motions);
    Evaluation refit_ev;
    const Pose refit_polished = polishPose(ctx, refit, scratch, &refit_ev, t, r);
    const Pose moved = snapped.inverse() * refit;
    if (moved.translation().norm() < 1e-9 && Eigen::AngleAxisd(moved.linear()).angle() < 1e-9) {
      if (ev) *ev = refit_ev;  // the refit kept no step: both searches would start alike
      return refit_polished;
    }
    Evaluation snapped_ev;
    const Pose snapped_polished = polishPose(ctx, snapped, scratch, &snapped_ev, t, r);
    const bool refit_better = refit_ev.score > snapped_ev.score;
    if (ev) *ev = refit_better ? refit_ev : snapped_ev;
    return refit_better ? refit_polished : snapped_polished;
  }
  // Free: the surfaces fix the rotation well (point-to-plane on every face seen); what they
  // leave loose is the slide, so only the position is searched.
  const std::vector<Eigen::Vector3d> axes = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                             Eigen::Vector3d::UnitZ()};
  return polishPose(ctx, pose, scratch, ev, axes, {});
}

// What one pixel says for the model at a rendered pose rather than whatever else the scene
// holds: a depth on the predicted surface counts for it, one beyond it (the sensor saw
// through the model: free space violated) twice against, no return where a face is seen
// head-on half against; a nearer depth is neutral (an occluder explains it as well as it
// explains any depth). Counts, not a graded fit: contenders are refined to a fraction of a
// millimetre, and a graded fit would rank them by that residue rather than by what they
// explain.
double pixelEvidence(const Context& ctx, const Rendered& rd, int u, int v) {
  if (!rd.inside(u, v)) return 0.0;
  const int k = rd.at(u, v);
  const int f = rd.face[k];
  if (f < 0) return 0.0;
  const CameraModel& cam = ctx.map.camera();
  const Eigen::Vector3d ray = ctx.ray(u, v);
  if (-rd.normal[f].dot(ray) / ctx.rayLength(u, v) < 0.17) return 0.0;  // no return to expect
  const double z = rd.z[k];
  const double d = ctx.map.data()[static_cast<size_t>(v) * cam.width + u];
  const double fine = 5e-4 + 2.0 * ctx.options.noise_sigma;
  if (ctx.has_table && ctx.heightAboveTable(ray * z) < fine &&
      (d <= 0.0 || d >= z - ctx.depth_tol)) {
    return 0.0;  // the table explains it whatever the pose
  }
  if (d <= 0.0) return -0.5;
  // On the surface within the noise (and a little pose error): tighter than the verification's
  // tolerance, which lets a twin's few-millimetre differences pass as explained.
  const double sigma = std::hypot(ctx.options.noise_sigma, 5e-4);
  if (std::abs(d - z) <= 2.5 * sigma) return 1.0;
  return d > z + ctx.depth_tol ? -2.0 : 0.0;
}

// How much better pose a explains the map than pose b (the evidence over the pixels either
// predicts), and the fraction of the smaller footprint both cover.
struct Comparison {
  double evidence = 0.0;
  double overlap = 0.0;
};
Comparison compareEvidence(const Context& ctx, const Pose& a, const Pose& b, Scratch& sa,
                           Scratch& sb) {
  Comparison out;
  const bool ra = renderModel(ctx, a, sa.render, 0);
  const bool rb = renderModel(ctx, b, sb.render, 0);
  if (!ra && !rb) return out;
  const Rendered& x = sa.render;
  const Rendered& y = sb.render;
  int u0 = std::numeric_limits<int>::max(), v0 = u0, u1 = -1, v1 = -1;
  for (const Rendered* r : {&x, &y}) {
    if (r->w <= 0 || r->h <= 0) continue;
    u0 = std::min(u0, r->u0);
    v0 = std::min(v0, r->v0);
    u1 = std::max(u1, r->u0 + r->w - 1);
    v1 = std::max(v1, r->v0 + r->h - 1);
  }
  int na = 0, nb = 0, both = 0;
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      const bool in_a = ra && x.inside(u, v) && x.face[x.at(u, v)] >= 0;
      const bool in_b = rb && y.inside(u, v) && y.face[y.at(u, v)] >= 0;
      na += in_a;
      nb += in_b;
      both += in_a && in_b;
      if (in_a) out.evidence += pixelEvidence(ctx, x, u, v);
      if (in_b) out.evidence -= pixelEvidence(ctx, y, u, v);
    }
  }
  out.overlap = std::min(na, nb) > 0 ? static_cast<double>(both) / std::min(na, nb) : 0.0;
  return out;
}

bool inRegion(const Context& ctx, const Pose& model_in_camera) {
  if (!ctx.options.use_region) return true;
  const Pose world = ctx.map.camera().pose * model_in_camera;
  const double margin = 0.01;
  if (!ctx.options.region.contains(world * ctx.model.center_of_mass, margin)) return false;
  return true;
}

bool aboveSupport(const Context& ctx, const Polyhedron& model, const Pose& model_in_camera) {
  if (!ctx.options.use_region) return true;
  const Pose world = ctx.map.camera().pose * model_in_camera;
  double lowest = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& v : model.vertices()) lowest = std::min(lowest, (world * v).z());
  if (lowest < ctx.options.region.min.z() - 0.01) return false;
  return !ctx.options.resting_on_support || lowest <= ctx.options.region.min.z() + 0.01;
}

// With options.resting_on_support, whether a refined pose is one the part can rest in: within
// 5 degrees of a stable placement (a refined pose within 15 is snapped onto it) and its lowest
// point within 3 mm of the table. aboveSupport's centimetre is for the raw hypotheses; a pose
// refined tipped over, sunk into the table or floating above it is a model fitted into something
// else (a clutter box whose faces happen to lie where the model's would), not the part put down.
// The tilt (rad) of a pose from the nearest of the part's stable placements.
double placementTilt(const Context& ctx, const Pose& model_in_camera) {
  const Pose world = ctx.map.camera().pose * model_in_camera;
  double best_cos = -1.0;
  for (const auto& placement : ctx.model.placements) {
    const Eigen::Matrix3d m = world.linear() * placement.rotation.transpose();
    best_cos = std::max(best_cos, m(2, 2));
  }
  return std::acos(std::clamp(best_cos, -1.0, 1.0));
}

bool restsOnSupport(const Context& ctx, const Polyhedron& model, const Pose& model_in_camera) {
  if (!ctx.options.use_region || !ctx.options.resting_on_support) return true;
  const Pose world = ctx.map.camera().pose * model_in_camera;
  double lowest = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& v : model.vertices()) lowest = std::min(lowest, (world * v).z());
  if (std::abs(lowest - ctx.options.region.min.z()) > 0.003) return false;
  return placementTilt(ctx, model_in_camera) <= 5.0 * kPi / 180.0;
}

PoseHypothesis toHypothesis(const DepthMap& map, const Pose& pose, const Evaluation& ev) {
  PoseHypothesis h;
  h.model_in_camera = pose;
  h.model_in_world = map.camera().pose * pose;
  h.score = ev.score;
  h.predicted = ev.predicted;
  h.explained = ev.explained;
  h.violated = ev.violated;
  h.occluded = ev.occluded;
  h.missing = ev.missing;
  h.outline = ev.outline;
  h.continued = ev.continued;
  h.edge_considered = ev.edge_considered;
  h.edge_supported = ev.edge_supported;
  return h;
}

}  // namespace

LocateReport Localizer::locate(const DepthMap& map, const LocateOptions& options) const {
  HANDEY_THROW_UNLESS(!map.data().empty() && map.width() > 0 && map.height() > 0, "", "depth",
                      "the depth map is empty");
  HANDEY_THROW_UNLESS(map.validCount() > 0, "", "depth", "the depth map has no valid pixel");
  const auto t_start = Clock::now();
  if (options.stop.stopNow()) {
    LocateReport report;
    report.stage.finish(options.stop.status(), "stopped before reading the depth map");
    return report;
  }
  // The edge detector keeps its own (1 mm) thresholds: tuned to the sensor's noise, they
  // drop the short edges of small parts at 2 mm, and spurious creases cost less than that.
  MapBuffers& buffers = mapBuffers();
  detectEdges(map, options.edges, buffers.edges);
  std::vector<Segment3> segments = fitSegments(map, buffers.edges, options.edges);
  edgeDistanceField(buffers);
  const double edges_ms = msSince(t_start);
  LocateReport report = locateWith(map, std::move(segments), buffers.distance, options);
  // The edges phase goes first, as it ran.
  report.stage.timing.phases_ms.insert(report.stage.timing.phases_ms.begin(), {"edges", edges_ms});
  report.stage.timing.total_ms += edges_ms;
  return report;
}

LocateReport Localizer::locate(const DepthMap& map, std::vector<Segment3> segments,
                               const LocateOptions& options) const {
  HANDEY_THROW_UNLESS(!map.data().empty() && map.width() > 0 && map.height() > 0, "", "depth",
                      "the depth map is empty");
  HANDEY_THROW_UNLESS(map.validCount() > 0, "", "depth", "the depth map has no valid pixel");
  MapBuffers& buffers = mapBuffers();
  detectEdges(map, options.edges, buffers.edges);
  edgeDistanceField(buffers);
  return locateWith(map, std::move(segments), buffers.distance, options);
}

namespace {

// ---- the steps of Localizer::locateWith ---------------------------------------------------

// What the steps share: the context of this map, the part and its symmetries.
struct Search {
  const Context& ctx;
  const Polyhedron& part;
  const std::vector<Pose>& symmetries;
};

// Only the longest segments take part in forming pairs; all of them vote.
// With a search region, only segments near it (within the model's size) form pairs.
std::vector<int> pairableSegments(const Context& ctx) {
  const int max_pair_segments = 40;
  std::vector<int> pairable;
  for (int k = 0; k < static_cast<int>(ctx.segments.size()); ++k) {
    if (static_cast<int>(pairable.size()) >= max_pair_segments) break;
    if (ctx.options.use_region) {
      const Eigen::Vector3d mid = ctx.map.camera().pose * ctx.segments[k].midpoint();
      if (!ctx.options.region.contains(mid, 0.5 * ctx.model.diameter + 0.01)) continue;
    }
    pairable.push_back(k);
  }
  return pairable;
}

// The hypotheses generated from the segments, each kept with its edge support when its
// segments lie on their edges at its pose.
struct Hypotheses {
  const Search& search;
  std::vector<Candidate> candidates;
  int generated = 0;

  void consider(const Pose& pose, int a, int edge_a, int b, int edge_b) {
    ++generated;
    const Context& ctx = search.ctx;
    if (!inRegion(ctx, pose)) return;
    // Both segments must lie on their edges at this pose.
    const Pose inverse = pose.inverse();
    if (onEdge(ctx, inverse, ctx.segments[a], edge_a) < 0.0 ||
        onEdge(ctx, inverse, ctx.segments[b], edge_b) < 0.0)
      return;
    if (!aboveSupport(ctx, search.part, pose)) return;
    std::vector<SegmentMatch> matches;
    const double support = edgeSupport(ctx, pose, &matches);
    candidates.push_back({pose, support, std::move(matches)});
  }
  void considerSingle(const Pose& pose, int a, int edge_a) {
    ++generated;
    const Context& ctx = search.ctx;
    if (!inRegion(ctx, pose)) return;
    if (onEdge(ctx, pose.inverse(), ctx.segments[a], edge_a) < 0.0) return;
    if (!aboveSupport(ctx, search.part, pose)) return;
    std::vector<SegmentMatch> matches;
    const double support = edgeSupport(ctx, pose, &matches);
    candidates.push_back({pose, support, std::move(matches)});
  }
};

// Runs generate(k, part) for k in [0, n) on the task pool, each into a part of its own, then
// appends the parts to `out` in the order of k: the hypotheses come in the order one thread
// would have found them.
template <typename Generate>
void generateInOrder(size_t n, Hypotheses& out, const Generate& generate) {
  std::vector<Hypotheses> parts(n, Hypotheses{out.search, {}, 0});
  forEachIndependent(n, [&](size_t k, Scratch&) { generate(k, parts[k]); });
  for (Hypotheses& part : parts) {
    out.generated += part.generated;
    out.candidates.insert(out.candidates.end(), std::make_move_iterator(part.candidates.begin()),
                          std::make_move_iterator(part.candidates.end()));
  }
}

// Two scene segments on non-parallel lines matched to a model edge pair of the same angle
// and distance.
void hypothesesFromPairs(const std::vector<int>& pairable, Hypotheses& out) {
  const Context& ctx = out.search.ctx;
  const LocateOptions& options = ctx.options;
  const Localizer::Prepared& model = ctx.model;
  const auto& segs = ctx.segments;
  const int n_pair = static_cast<int>(pairable.size());
  const double cos_flat = std::cos(kMinPairAngle);
  generateInOrder(static_cast<size_t>(n_pair), out, [&](size_t k, Hypotheses& part) {
    const int ia = static_cast<int>(k);
    for (int ib = ia + 1; ib < n_pair; ++ib) {
      const int a = pairable[ia], b = pairable[ib];
      const Eigen::Vector3d ua = segs[a].direction(), ub = segs[b].direction();
      const double dot_s = ua.dot(ub);
      if (std::abs(dot_s) > cos_flat) continue;
      if (segmentDistance(segs[a], segs[b]) > model.diameter + options.distance_tolerance) continue;
      const double angle_s = std::acos(std::min(1.0, std::abs(dot_s)));
      const LineClosest cs = closestPoints(segs[a].midpoint(), ua, segs[b].midpoint(), ub);
      auto lo = std::lower_bound(
          model.pairs.begin(), model.pairs.end(), angle_s - options.angle_tolerance,
          [](const Localizer::Prepared::EdgePair& p, double v) { return p.angle < v; });
      for (auto it = lo; it != model.pairs.end() && it->angle <= angle_s + options.angle_tolerance;
           ++it) {
        if (std::abs(it->distance - cs.distance) > options.distance_tolerance) continue;
        if (segs[a].length() > model.edges[it->i].length + 2 * options.distance_tolerance ||
            segs[b].length() > model.edges[it->j].length + 2 * options.distance_tolerance)
          continue;
        const Eigen::Vector3d& vi = model.edges[it->i].dir;
        const Eigen::Vector3d& vj = model.edges[it->j].dir;
        for (int sa : {1, -1}) {
          for (int sb : {1, -1}) {
            // The signs must reproduce the model's signed angle unless it is near 90 degrees.
            if (std::abs(it->dot) > 0.15 && (sa * sb * dot_s) * it->dot < 0) continue;
            const Eigen::Matrix3d r = rotationFromPairs(vi, vj, sa * ua, sb * ub);
            Pose pose = Pose::Identity();
            pose.linear() = r;
            pose.translation() = 0.5 * ((cs.c1 - r * it->ci) + (cs.c2 - r * it->cj));
            part.consider(pose, a, it->i, b, it->j);
          }
        }
      }
    }
  });
}

// Parallel pairs: two scene segments on parallel lines matched to two parallel model edges
// at the same distance. The position along the lines comes from aligning an end of one
// segment with the matching end of its edge (an end that is not occluded lies on a corner).
void hypothesesFromParallelPairs(const std::vector<int>& pairable, Hypotheses& out) {
  const Context& ctx = out.search.ctx;
  const LocateOptions& options = ctx.options;
  const Localizer::Prepared& model = ctx.model;
  const auto& segs = ctx.segments;
  const int n_pair = static_cast<int>(pairable.size());
  const double cos_parallel = std::cos(options.angle_tolerance);
  generateInOrder(static_cast<size_t>(n_pair), out, [&](size_t k, Hypotheses& part) {
    const int ia = static_cast<int>(k);
    for (int ib = 0; ib < n_pair; ++ib) {
      if (ia == ib) continue;
      const int a = pairable[ia], b = pairable[ib];
      const Eigen::Vector3d ua = segs[a].direction();
      Eigen::Vector3d ub = segs[b].direction();
      const double dot_s = ua.dot(ub);
      if (std::abs(dot_s) < cos_parallel) continue;
      if (dot_s < 0) ub = -ub;
      const Eigen::Vector3d u = (ua + ub).normalized();
      const Eigen::Vector3d off = segs[b].midpoint() - segs[a].midpoint();
      const Eigen::Vector3d perp = off - off.dot(u) * u;
      const double dist_s = perp.norm();
      if (dist_s < options.distance_tolerance) continue;
      if (dist_s > model.diameter + options.distance_tolerance) continue;
      const Eigen::Vector3d w_s = perp / dist_s;
      auto lo = std::lower_bound(
          model.parallel_pairs.begin(), model.parallel_pairs.end(),
          dist_s - options.distance_tolerance,
          [](const Localizer::Prepared::ParallelPair& p, double v) { return p.distance < v; });
      for (auto it = lo;
           it != model.parallel_pairs.end() && it->distance <= dist_s + options.distance_tolerance;
           ++it) {
        const auto& ei = model.edges[it->i];
        if (segs[a].length() > ei.length + 2 * options.distance_tolerance ||
            segs[b].length() > model.edges[it->j].length + 2 * options.distance_tolerance)
          continue;
        for (int sa : {1, -1}) {
          const Eigen::Matrix3d r = rotationFromPairs(ei.dir, it->perpendicular, sa * u, w_s);
          // The position along the lines: an end of segment a or of segment b on the
          // matching end of its edge (an end that is not occluded lies on a corner).
          const Eigen::Vector3d dir_c = r * ei.dir;
          const auto& ej = model.edges[it->j];
          const Eigen::Vector3d base = segs[a].p0 - r * ei.p0;  // puts line i on line a
          for (int align = 0; align < 4; ++align) {
            const Segment3& seg = align < 2 ? segs[a] : segs[b];
            const auto& edge = align < 2 ? ei : ej;
            const double s0 = seg.p0.dot(dir_c), s1 = seg.p1.dot(dir_c);
            const bool low = align % 2 == 0;
            const Eigen::Vector3d seg_end = (low == (s0 < s1)) ? seg.p0 : seg.p1;
            // The edge's ends along dir_c (edge j may run the other way).
            const Eigen::Vector3d far_end = edge.p0 + edge.length * edge.dir;
            const bool agrees = edge.dir.dot(ei.dir) > 0;
            const Eigen::Vector3d model_end = (low == agrees) ? edge.p0 : far_end;
            Pose pose = Pose::Identity();
            pose.linear() = r;
            const double shift = (seg_end - (base + r * model_end)).dot(dir_c);
            pose.translation() = base + shift * dir_c;
            part.consider(pose, a, it->i, b, it->j);
          }
        }
      }
    }
  });
}

// An inclined edge of a placement (a part tipped onto a slanted face), its ends pa and pb
// placed: its slope must match the segment's, the headings give the yaw, and the heights of
// the segment's points tell where along the edge they lie, so one segment whose ends are
// both hidden still fixes the pose.
void hypothesesOnInclinedEdge(const std::vector<int>& pairable,
                              const Localizer::Prepared::Placement& placement, int e,
                              const Eigen::Vector3d& pa, const Eigen::Vector3d& pb,
                              Hypotheses& out) {
  const Context& ctx = out.search.ctx;
  const LocateOptions& options = ctx.options;
  const auto& me = ctx.model.edges[static_cast<size_t>(e)];
  const auto& segs = ctx.segments;
  const Pose& camera = ctx.map.camera().pose;
  const Pose world_to_camera = camera.inverse();
  const double table_z = options.region.min.z();
  const Eigen::Vector3d ed = (pb - pa).normalized();
  if (std::abs(pb.z() - pa.z()) < 0.01 || ed.head<2>().norm() < 0.2) return;
  for (int k : pairable) {
    for (int flip = 0; flip < 2; ++flip) {
      const Eigen::Vector3d w0 = camera * (flip ? segs[k].p1 : segs[k].p0);
      const Eigen::Vector3d w1 = camera * (flip ? segs[k].p0 : segs[k].p1);
      const Eigen::Vector3d sd = (w1 - w0).normalized();
      if (std::abs(sd.z() - ed.z()) > std::sin(options.angle_tolerance)) continue;
      if (sd.head<2>().norm() < 0.2) continue;
      if ((w1 - w0).norm() > me.length + 2 * options.distance_tolerance) continue;
      const double yaw = std::atan2(sd.y(), sd.x()) - std::atan2(ed.y(), ed.x());
      const Eigen::Matrix3d rz =
          Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const Eigen::Vector3d mid = 0.5 * (w0 + w1);
      const double t = (mid.z() - table_z - pa.z()) / (pb.z() - pa.z());
      if (t < 0.0 || t > 1.0) continue;
      const Eigen::Vector3d on_edge = rz * (pa + t * (pb - pa));
      Pose world = Pose::Identity();
      world.linear() = rz * placement.rotation;
      world.translation() =
          Eigen::Vector3d(mid.x() - on_edge.x(), mid.y() - on_edge.y(), table_z + placement.lift);
      out.considerSingle(world_to_camera * world, k, e);
    }
  }
}

// A horizontal edge of a placement, its ends pa and pb placed: a segment at its height gives
// the yaw, and one of the segment's ends on one of the edge's the position.
void hypothesesOnLevelEdge(const std::vector<int>& pairable,
                           const Localizer::Prepared::Placement& placement, int e,
                           const Eigen::Vector3d& pa, const Eigen::Vector3d& pb, Hypotheses& out) {
  const Context& ctx = out.search.ctx;
  const LocateOptions& options = ctx.options;
  const auto& me = ctx.model.edges[static_cast<size_t>(e)];
  const auto& segs = ctx.segments;
  const Pose& camera = ctx.map.camera().pose;
  const Pose world_to_camera = camera.inverse();
  const double table_z = options.region.min.z();
  const double height_tol = 0.012;
  const double h = 0.5 * (pa.z() + pb.z());
  const double edge_angle = std::atan2(pb.y() - pa.y(), pb.x() - pa.x());
  for (int k : pairable) {
    const Eigen::Vector3d w0 = camera * segs[k].p0, w1 = camera * segs[k].p1;
    if (std::abs(w0.z() - w1.z()) > height_tol) continue;
    if (std::abs(0.5 * (w0.z() + w1.z()) - table_z - h) > height_tol) continue;
    const Eigen::Vector2d sd = (w1 - w0).head<2>();
    if (sd.norm() > me.length + 2 * options.distance_tolerance) continue;
    const double seg_angle = std::atan2(sd.y(), sd.x());
    for (int flip = 0; flip < 2; ++flip) {
      const double yaw = seg_angle - edge_angle + (flip ? kPi : 0.0);
      const Eigen::Matrix3d rz =
          Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const Eigen::Vector3d ra = rz * pa, rb = rz * pb;
      // Without the flip the edge runs from pa to pb along the segment's w0 -> w1.
      const Eigen::Vector3d& start = flip ? rb : ra;
      const Eigen::Vector3d& end = flip ? ra : rb;
      for (int align = 0; align < 2; ++align) {
        const Eigen::Vector2d txy =
            align == 0 ? (w0 - start).head<2>().eval() : (w1 - end).head<2>().eval();
        Pose world = Pose::Identity();
        world.linear() = rz * placement.rotation;
        world.translation() =
            Eigen::Vector3d(txy.x(), txy.y(), table_z) + Eigen::Vector3d(0, 0, placement.lift);
        out.considerSingle(world_to_camera * world, k, e);
      }
    }
  }
}

// A part resting on the table has three degrees of freedom per stable placement: one scene
// segment on one of the placed model's horizontal edges, at the right height, pins the yaw
// and, with one of its ends on the edge's end, the position. This finds parts whose other
// edges are hidden or too short to be fitted.
void hypothesesFromRestingSegments(const std::vector<int>& pairable, Hypotheses& out) {
  const Localizer::Prepared& model = out.search.ctx.model;
  const size_t n_edges = model.edges.size();
  generateInOrder(model.placements.size() * n_edges, out, [&](size_t k, Hypotheses& part) {
    const auto& placement = model.placements[k / n_edges];
    const size_t e = k % n_edges;
    const auto& me = model.edges[e];
    const Eigen::Vector3d pa = placement.rotation * me.p0 + Eigen::Vector3d(0, 0, placement.lift);
    const Eigen::Vector3d pb =
        placement.rotation * (me.p0 + me.length * me.dir) + Eigen::Vector3d(0, 0, placement.lift);
    if (std::abs(pa.z() - pb.z()) > 0.004) {
      hypothesesOnInclinedEdge(pairable, placement, static_cast<int>(e), pa, pb, part);
    } else {
      hypothesesOnLevelEdge(pairable, placement, static_cast<int>(e), pa, pb, part);
    }
  });
}

// One representative per pose (up to the model's symmetries), best supported first, at most
// max_verified.
std::vector<Candidate> distinctHypotheses(const Search& search, std::vector<Candidate> candidates) {
  const Localizer::Prepared& model = search.ctx.model;
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& x, const Candidate& y) { return x.support > y.support; });
  std::vector<Candidate> distinct;
  for (Candidate& c : candidates) {
    if (static_cast<int>(distinct.size()) >= search.ctx.options.max_verified) break;
    bool dup = false;
    // The centre of mass is the same under every symmetry: a cheap test first.
    const Eigen::Vector3d com = c.pose * model.center_of_mass;
    for (const Candidate& d : distinct) {
      if ((d.pose * model.center_of_mass - com).squaredNorm() > 0.004 * 0.004) continue;
      const PoseError err = symmetricPoseError(d.pose, c.pose, search.symmetries);
      if (err.translation < 0.004 && err.rotation < 0.04) {
        dup = true;
        break;
      }
    }
    if (!dup) distinct.push_back(std::move(c));
  }
  return distinct;
}

// A hypothesis with its evaluation against the map.
struct Scored {
  Pose pose;
  Evaluation ev;
  std::vector<SegmentMatch> matches;
};

void sortByScore(std::vector<Scored>::iterator begin, std::vector<Scored>::iterator end) {
  std::stable_sort(begin, end,
                   [](const Scored& x, const Scored& y) { return x.ev.score > y.ev.score; });
}

// The distinct hypotheses scored, best first: a quick pass on a quarter of the samples, then
// the full score for the best of them, and the half-turn twins of the best few.
std::vector<Scored> scoreHypotheses(const Search& search, const std::vector<Candidate>& distinct,
                                    int& verified) {
  const Context& ctx = search.ctx;
  std::vector<Scored> scored(distinct.size());
  forEachIndependent(distinct.size(), [&](size_t k, Scratch& zbuf) {
    scored[k] = {distinct[k].pose, evaluate(ctx, distinct[k].pose, zbuf, nullptr, 4),
                 distinct[k].matches};
  });
  verified += static_cast<int>(distinct.size());
  sortByScore(scored.begin(), scored.end());
  if (scored.size() > 32) scored.resize(32);
  forEachIndependent(scored.size(), [&](size_t k, Scratch& zbuf) {
    scored[k].ev = evaluate(ctx, scored[k].pose, zbuf);
  });
  sortByScore(scored.begin(), scored.end());
  // A part that is nearly symmetric (a groove off-centre, a chamfer on one side) looks almost
  // the same turned half a turn about one of its principal axes: the best hypotheses' twins
  // are scored too, so that the better explanation of the details wins. Which twins are new
  // depends on the poses alone (those taken before included), so they are chosen first and
  // scored after.
  const size_t n_scored = scored.size();
  const size_t n_twins = std::min<size_t>(6, scored.size());
  for (size_t k = 0; k < n_twins; ++k) {
    for (const Pose& flip : ctx.model.flips) {
      const Pose twin = scored[k].pose * flip;
      if (!inRegion(ctx, twin) || !aboveSupport(ctx, search.part, twin)) continue;
      bool dup = false;
      for (const Scored& other : scored) {
        const PoseError err = symmetricPoseError(other.pose, twin, search.symmetries);
        if (err.translation < 0.004 && err.rotation < 0.04) dup = true;
      }
      if (dup) continue;
      scored.push_back({twin, {}, {}});
    }
  }
  forEachIndependent(scored.size() - n_scored, [&](size_t k, Scratch& zbuf) {
    Scored& t = scored[n_scored + k];
    t.ev = evaluate(ctx, t.pose, zbuf);
    edgeSupport(ctx, t.pose, &t.matches);
  });
  sortByScore(scored.begin(), scored.end());
  return scored;
}

// The most promising refined and scored again; returns how many, now first in `scored`, best
// first.
int refineMostPromising(const Search& search, std::vector<Scored>& scored) {
  const Context& ctx = search.ctx;
  const LocateOptions& options = ctx.options;
  // A resting part's hypotheses tipped far off every stable placement do not refine into one:
  // the refinement goes to those that can (the others after them, in score order).
  if (options.refine && options.use_region && options.resting_on_support) {
    std::stable_partition(scored.begin(), scored.end(), [&](const Scored& s) {
      return placementTilt(ctx, s.pose) <= 15.0 * kPi / 180.0;
    });
  }
  const int n_refine = std::min<int>(12, static_cast<int>(scored.size()));
  // Each hypothesis is refined on its own.
  if (options.refine) {
    forEachIndependent(static_cast<size_t>(n_refine), [&](size_t k, Scratch& zbuf) {
      Evaluation ev;
      const Pose refined = refineAndPolish(ctx, scored[k].pose, zbuf, &ev);
      if (ev.score >= scored[k].ev.score - 0.02 && inRegion(ctx, refined) &&
          aboveSupport(ctx, search.part, refined)) {
        scored[k].pose = refined;
        scored[k].ev = ev;
        scored[k].matches.clear();
        edgeSupport(ctx, refined, &scored[k].matches);
      }
    });
  }
  sortByScore(scored.begin(), scored.begin() + n_refine);
  return n_refine;
}

// The half-turn twins of the best, refined and polished as it was: a twin scored as it comes
// (a millimetre off) loses to a polished pose even where it explains the details better.
// They join the first n_refine, which are sorted again; returns their new count.
int addRefinedTwinsOfBest(const Search& search, std::vector<Scored>& scored, int n_refine) {
  const Context& ctx = search.ctx;
  // The twins are refined each on its own, then taken in order.
  struct Refined {
    bool started = false;
    Pose pose = Pose::Identity();
    Evaluation ev;
  };
  std::vector<Refined> refined_twins(ctx.model.flips.size());
  forEachIndependent(refined_twins.size(), [&](size_t k, Scratch& zbuf) {
    const Pose start = scored.front().pose * ctx.model.flips[k];
    if (!inRegion(ctx, start) || !aboveSupport(ctx, search.part, start)) return;
    refined_twins[k].started = true;
    refined_twins[k].pose = refineAndPolish(ctx, start, zbuf, &refined_twins[k].ev);
  });
  std::vector<Scored> twins;
  for (const Refined& r : refined_twins) {
    if (!r.started) continue;
    const Pose& refined = r.pose;
    const Evaluation& ev = r.ev;
    if (!inRegion(ctx, refined) || !aboveSupport(ctx, search.part, refined)) continue;
    bool dup = false;
    for (int k = 0; k < n_refine && !dup; ++k) {
      const PoseError err = symmetricPoseError(scored[k].pose, refined, search.symmetries);
      dup = err.translation < 0.002 && err.rotation < 0.02;
    }
    for (const Scored& t : twins) {
      const PoseError err = symmetricPoseError(t.pose, refined, search.symmetries);
      dup = dup || (err.translation < 0.002 && err.rotation < 0.02);
    }
    if (dup) continue;
    Scored t{refined, ev, {}};
    edgeSupport(ctx, refined, &t.matches);
    twins.push_back(std::move(t));
  }
  scored.insert(scored.begin() + n_refine, twins.begin(), twins.end());
  n_refine += static_cast<int>(twins.size());
  sortByScore(scored.begin(), scored.begin() + n_refine);
  return n_refine;
}

// Which of the refined hypotheses may be the answer, and which the evidence cannot tell from
// the one put first.
struct Decision {
  int n_admissible = 0;            // the first n_admissible rest in a stable placement
  std::vector<int> evidence_ties;  // indices into scored
};

Decision decideByEvidence(const Search& search, std::vector<Scored>& scored, int n_refine,
                          Scratch& zbuf) {
  const Context& ctx = search.ctx;
  const LocateOptions& options = ctx.options;
  Decision decision;
  // A part put down on the table rests in one of its stable placements: a refined pose that
  // does not cannot be the answer. Such poses go after the others (the first n_admissible), to
  // be reported only as alternatives where the map itself cannot tell them from the answer.
  decision.n_admissible = n_refine;
  if (options.refine && options.use_region && options.resting_on_support) {
    const auto admissible_end = std::stable_partition(
        scored.begin(), scored.begin() + n_refine,
        [&](const Scored& s) { return restsOnSupport(ctx, search.part, s.pose); });
    decision.n_admissible = static_cast<int>(admissible_end - scored.begin());
  }
  // The score is a fraction of what each pose predicts, so that poses of different sizes in
  // view compare; but of two poses over the same part of the map (a half-turn twin, a pose
  // slid under an occluder) it favours the one that tucks more of itself out of sight. The
  // evidence over the pixels either predicts decides between such contenders: the pose that
  // explains more of the observed points and sees through fewer wins.
  if (n_refine > 1) {
    Scratch other;
    int best = 0;
    for (int k = 1; k < decision.n_admissible; ++k) {
      if (scored[k].ev.score < scored[best].ev.score - kContenderMargin) continue;
      const Comparison c = compareEvidence(ctx, scored[k].pose, scored[best].pose, zbuf, other);
      if (c.overlap >= 0.5 && c.evidence > kEvidenceMargin) best = k;
    }
    if (best > 0) std::rotate(scored.begin(), scored.begin() + best, scored.begin() + best + 1);
    // Contenders the evidence cannot tell from the winner (a twin whose telling detail is
    // hidden) are reported as alternatives even where their score is lower.
    for (int k = 1; k < n_refine; ++k) {
      if (scored[k].ev.score < scored.front().ev.score - kContenderMargin) continue;
      const Comparison c = compareEvidence(ctx, scored[k].pose, scored.front().pose, zbuf, other);
      if (c.overlap >= 0.5 && c.evidence >= -kEvidenceMargin) decision.evidence_ties.push_back(k);
    }
  }
  return decision;
}

// The answer (the first of `scored`), its symmetric equivalents and the alternatives, or why
// there is none.
void reportOutcome(const Search& search, const std::vector<Scored>& scored, int n_refine,
                   const Decision& decision, LocateReport& report) {
  const DepthMap& map = search.ctx.map;
  const LocateOptions& options = search.ctx.options;
  const std::vector<Pose>& symmetries = search.symmetries;
  const int n_admissible = decision.n_admissible;
  const std::vector<int>& evidence_ties = decision.evidence_ties;
  auto toHypothesisOf = [&](const Scored& s) {
    PoseHypothesis h = toHypothesis(map, s.pose, s.ev);
    h.matches = s.matches;
    return h;
  };
  if (!scored.empty()) report.best_score_seen = std::max(0.0, scored.front().ev.score);
  if (scored.empty() || n_admissible == 0 || scored.front().ev.score < options.min_score) {
    report.found = false;
    if (report.segments.size() < 2) {
      report.stage.reason = "fewer than two straight edges were found in the depth map";
    } else if (scored.empty()) {
      report.stage.reason = "no pair of scene edges is compatible with the model's edges" +
                            std::string(options.use_region ? " inside the search region" : "");
    } else if (n_admissible == 0) {
      report.stage.reason = "no hypothesis rests on the support in a stable placement of the part";
    } else {
      report.stage.reason = "the best hypothesis explains too little of the depth map (score " +
                            std::to_string(scored.front().ev.score) + " < " +
                            std::to_string(options.min_score) + ")";
    }
    return;
  }
  report.found = true;
  report.best = toHypothesisOf(scored.front());
  for (size_t k = 1; k < symmetries.size(); ++k) {
    PoseHypothesis h = report.best;
    h.model_in_camera = report.best.model_in_camera * symmetries[k];
    h.model_in_world = map.camera().pose * h.model_in_camera;
    report.equivalent.push_back(h);
  }
  for (int k = 1; k < n_refine; ++k) {
    const bool tie =
        std::find(evidence_ties.begin(), evidence_ties.end(), k) != evidence_ties.end();
    if (!tie && (k >= n_admissible ||
                 scored[k].ev.score < scored.front().ev.score - options.ambiguity_margin)) {
      continue;
    }
    const PoseError err = symmetricPoseError(scored.front().pose, scored[k].pose, symmetries);
    if (err.translation < 0.005 && err.rotation < 0.05) continue;
    bool dup = false;
    for (const PoseHypothesis& alt : report.alternatives) {
      const PoseError e2 = symmetricPoseError(alt.model_in_camera, scored[k].pose, symmetries);
      if (e2.translation < 0.005 && e2.rotation < 0.05) dup = true;
    }
    if (!dup) report.alternatives.push_back(toHypothesisOf(scored[k]));
  }
}

}  // namespace

LocateReport Localizer::locateWith(const DepthMap& map, std::vector<Segment3> segments,
                                   const std::vector<float>& edge_distance,
                                   const LocateOptions& options) const {
  const auto t_start = Clock::now();
  LocateReport report;
  // A stopped search reports no pose, with the phase it stopped before.
  const auto stopped = [&](const char* before) {
    report.found = false;
    report.stage.finish(options.stop.status(), std::string("stopped before ") + before);
    report.stage.timing.total_ms = msSince(t_start);
    return report;
  };
  if (options.stop.stopNow()) return stopped("forming hypotheses");
  report.segments = std::move(segments);
  const Context ctx = makeContext(map, options, *prepared_, report.segments, &edge_distance);
  const Search search{ctx, *model_, symmetries_};
  const std::vector<int> pairable = pairableSegments(ctx);

  const auto t_match = Clock::now();
  Hypotheses hypotheses{search, {}, 0};
  hypothesesFromPairs(pairable, hypotheses);
  hypothesesFromParallelPairs(pairable, hypotheses);
  if (options.use_region && options.resting_on_support) {
    hypothesesFromRestingSegments(pairable, hypotheses);
  }
  report.hypotheses_generated = hypotheses.generated;
  const std::vector<Candidate> distinct =
      distinctHypotheses(search, std::move(hypotheses.candidates));
  report.stage.timing.add("match", msSince(t_match));
  if (options.stop.stopNow()) return stopped("verifying the hypotheses");

  const auto t_verify = Clock::now();
  Scratch zbuf;
  std::vector<Scored> scored = scoreHypotheses(search, distinct, report.hypotheses_verified);
  if (options.stop.stopNow()) return stopped("refining the best hypotheses");
  int n_refine = refineMostPromising(search, scored);
  if (options.refine && n_refine > 0) n_refine = addRefinedTwinsOfBest(search, scored, n_refine);
  const Decision decision = decideByEvidence(search, scored, n_refine, zbuf);
  report.stage.timing.add("verify", msSince(t_verify));

  reportOutcome(search, scored, n_refine, decision, report);
  report.stage.status = report.found ? StageStatus::Ok : StageStatus::NoSolution;
  report.stage.timing.total_ms = msSince(t_start);
  return report;
}

PoseHypothesis Localizer::verify(const DepthMap& map, const std::vector<Segment3>& segments,
                                 const Pose& model_in_camera, const LocateOptions& options) const {
  MapBuffers& buffers = mapBuffers();
  detectEdges(map, options.edges, buffers.edges);
  edgeDistanceField(buffers);
  const Context ctx = makeContext(map, options, *prepared_, segments, &buffers.distance);
  Scratch zbuf;
  const Evaluation ev = evaluate(ctx, model_in_camera, zbuf);
  PoseHypothesis h = toHypothesis(map, model_in_camera, ev);
  edgeSupport(ctx, model_in_camera, &h.matches);
  return h;
}

PoseHypothesis Localizer::refine(const DepthMap& map, const std::vector<Segment3>& segments,
                                 const Pose& model_in_camera, const LocateOptions& options) const {
  const Context ctx = makeContext(map, options, *prepared_, segments, nullptr);
  Scratch zbuf;
  return verify(map, segments, refinePose(ctx, model_in_camera, zbuf), options);
}

PoseError symmetricPoseError(const Pose& truth, const Pose& estimate,
                             const std::vector<Pose>& symmetries) {
  PoseError best{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  auto consider = [&](const Pose& candidate) {
    const Pose delta = truth.inverse() * candidate;
    const double rot = Eigen::AngleAxisd(delta.linear()).angle();
    const double trans = (truth.translation() - candidate.translation()).norm();
    if (rot + trans * 10.0 < best.rotation + best.translation * 10.0) best = {trans, rot};
  };
  if (symmetries.empty()) consider(estimate);
  for (const Pose& s : symmetries) consider(estimate * s);
  return best;
}

}  // namespace handey
