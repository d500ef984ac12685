#include "core/perception/edges.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Pose translation(double x, double y, double z) {
  Pose pose = Pose::Identity();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

// A 640 x 480 camera (fx = fy = 525) at `eye` looking at `target`, world z up.
CameraModel lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  CameraModel camera;
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  camera.pose = Pose::Identity();
  camera.pose.linear().col(0) = x;
  camera.pose.linear().col(1) = y;
  camera.pose.linear().col(2) = z;
  camera.pose.translation() = eye;
  return camera;
}

SimMesh boxMesh(const Eigen::Vector3d& size, const Pose& pose) {
  SimMesh mesh;
  mesh.geometry = std::make_shared<const Polyhedron>(Polyhedron::box(size));
  mesh.pose = pose;
  return mesh;
}

// A straight model edge in the optical frame and the kind of edge it should give.
struct TrueEdge {
  Eigen::Vector3d p0, p1;
  EdgeKind kind = EdgeKind::None;
  bool optional = false;  // touches the table: no jump, may or may not be found
};

double distanceToLine(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                      const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = (b - a).normalized();
  const Eigen::Vector3d w = p - a;
  return (w - w.dot(d) * d).norm();
}

double angleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized()))));
}

// The segment lies on the edge: direction within max_angle, both end points within max_dist
// of the edge's line and not beyond its ends by more than max_dist.
bool onEdge(const Segment3& s, const TrueEdge& e, double max_angle, double max_dist,
            double max_overhang = -1.0) {
  if (max_overhang < 0.0) max_overhang = max_dist;
  if (angleBetween(s.direction(), e.p1 - e.p0) > max_angle) return false;
  const Eigen::Vector3d d = (e.p1 - e.p0).normalized();
  const double len = (e.p1 - e.p0).norm();
  for (const Eigen::Vector3d& p : {s.p0, s.p1}) {
    if (distanceToLine(p, e.p0, e.p1) > max_dist) return false;
    const double t = (p - e.p0).dot(d);
    if (t < -max_overhang || t > len + max_overhang) return false;
  }
  return true;
}

// The visible edges of a solid in the optical frame: between two visible faces a crease,
// between a visible and a hidden face an outline (jump), unless the hidden face rests on the
// table (its normal points down), where the edge is a concave crease against the table.
std::vector<TrueEdge> visibleEdges(const Polyhedron& solid_world, const CameraModel& camera) {
  const Pose to_camera = camera.pose.inverse();
  const Eigen::Vector3d eye = camera.pose.translation();
  std::vector<TrueEdge> out;
  const auto& faces = solid_world.faces();
  auto visible = [&](const Face& f) { return f.normal.dot(eye - f.centroid) > 1e-9; };
  for (const Edge& e : solid_world.edges()) {
    const Face& fa = faces[e.face_a];
    const Face& fb = faces[e.face_b];
    const bool va = visible(fa), vb = visible(fb);
    if (!va && !vb) continue;
    TrueEdge t;
    t.p0 = to_camera * e.p0;
    t.p1 = to_camera * e.p1;
    if (va && vb) {
      t.kind = EdgeKind::Crease;
    } else {
      const Face& hidden = va ? fb : fa;
      t.kind = EdgeKind::Jump;
      t.optional = hidden.normal.z() < -0.99;
    }
    out.push_back(t);
  }
  return out;
}

// Distance from a world point to an axis-aligned box.
double distanceToBox(const Eigen::Vector3d& p, const Eigen::AlignedBox3d& box) {
  return box.exteriorDistance(p);
}

struct CubeView {
  CameraModel camera;
  Pose cube_pose;
  std::shared_ptr<const Polyhedron> cube_world;
  DepthMap map;
};

// A 10 cm cube on a large table, seen from about 1 m towards one of its top corners so
// that the top and two side faces are visible.
CubeView cubeView(double noise_sigma, uint64_t seed = 7) {
  CubeView view;
  view.cube_pose = poseFromXyzRpy(Eigen::Vector3d(0, 0, 0.05), Eigen::Vector3d(0, 0, 0.15));
  const Eigen::Vector3d target(0, 0, 0.05);
  const Eigen::Vector3d eye = target + 1.0 * Eigen::Vector3d(-0.62, -0.5, 0.6).normalized();
  view.camera = lookAt(eye, target);
  std::vector<SimMesh> meshes = {boxMesh(Eigen::Vector3d(0.1, 0.1, 0.1), view.cube_pose),
                                 boxMesh(Eigen::Vector3d(6, 6, 0.02), translation(0, 0, -0.01))};
  view.cube_world = std::make_shared<const Polyhedron>(
      Polyhedron::box(Eigen::Vector3d(0.1, 0.1, 0.1)).transformed(view.cube_pose));
  RangeSimOptions options;
  options.noise_sigma = noise_sigma;
  options.seed = seed;
  view.map = RangeFinderSim(meshes, noise_sigma).render(view.camera, options);
  return view;
}

void expectCubeEdgesFound(const CubeView& view, const std::vector<Segment3>& segs) {
  const std::vector<TrueEdge> truth = visibleEdges(*view.cube_world, view.camera);
  int required = 0;
  for (const TrueEdge& e : truth) {
    if (e.optional) continue;
    ++required;
    int matches = 0;
    for (const Segment3& s : segs) {
      if (s.kind == e.kind && onEdge(s, e, 2 * kDeg, 0.005)) {
        ++matches;
        EXPECT_GT(s.length(), 0.5 * (e.p1 - e.p0).norm()) << "a short piece of the edge";
      }
    }
    EXPECT_EQ(matches, 1) << edgeKindName(e.kind) << " edge " << e.p0.transpose() << " -> "
                          << e.p1.transpose();
  }
  EXPECT_EQ(required, 7);  // 3 creases between visible faces, 4 outline edges above the table
  // Every segment lies on one of the cube's edges (the table is bigger than the view).
  for (const Segment3& s : segs) {
    bool on_some = false;
    // Where an outline meets the table, the depth step fades below the jump threshold and
    // the last centimetre of the outline reads as a crease along the contact edge.
    for (const TrueEdge& e : truth) on_some = on_some || onEdge(s, e, 3 * kDeg, 0.006, 0.015);
    std::string nearest;
    for (const TrueEdge& e : truth) {
      nearest += " [" + std::to_string(angleBetween(s.direction(), e.p1 - e.p0) / kDeg) + " deg " +
                 std::to_string(distanceToLine(s.p0, e.p0, e.p1)) + " " +
                 std::to_string(distanceToLine(s.p1, e.p0, e.p1)) + " m]";
    }
    EXPECT_TRUE(on_some) << edgeKindName(s.kind) << " segment " << s.p0.transpose() << " -> "
                         << s.p1.transpose() << " (" << s.pixels.size()
                         << " px) is off the cube; edges:" << nearest;
    const Eigen::Vector3d w0 = view.camera.pose * s.p0, w1 = view.camera.pose * s.p1;
    EXPECT_LT(distanceToBox(w0, view.cube_world->bounds()), 0.015);
    EXPECT_LT(distanceToBox(w1, view.cube_world->bounds()), 0.015);
  }
}

TEST(EdgesCube, NoiseFreeCubeGivesItsVisibleEdges) {
  const CubeView view = cubeView(0.0);
  const std::vector<Segment3> segs = extractSegments(view.map);
  expectCubeEdgesFound(view, segs);
}

TEST(EdgesCube, NoisyCubeGivesItsVisibleEdges) {
  const CubeView view = cubeView(0.001);
  const std::vector<Segment3> segs = extractSegments(view.map);
  expectCubeEdgesFound(view, segs);
}

// Accuracy over a few noise seeds: every required edge matched, with the worst direction
// error and end-point distance printed (the figures of the issue note).
TEST(EdgesCube, AccuracyUnderNoiseOverSeveralSeeds) {
  double worst_angle = 0.0, worst_dist = 0.0, worst_overhang = 0.0;
  int matched = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const CubeView view = cubeView(0.001, seed);
    const std::vector<Segment3> segs = extractSegments(view.map);
    for (const TrueEdge& e : visibleEdges(*view.cube_world, view.camera)) {
      if (e.optional) continue;
      const Segment3* best = nullptr;
      for (const Segment3& s : segs) {
        if (s.kind == e.kind && onEdge(s, e, 2 * kDeg, 0.005)) best = &s;
      }
      ASSERT_NE(best, nullptr) << "seed " << seed << ": " << edgeKindName(e.kind) << " edge "
                               << e.p0.transpose() << " -> " << e.p1.transpose();
      ++matched;
      worst_angle = std::max(worst_angle, angleBetween(best->direction(), e.p1 - e.p0));
      const Eigen::Vector3d d = (e.p1 - e.p0).normalized();
      for (const Eigen::Vector3d& p : {best->p0, best->p1}) {
        worst_dist = std::max(worst_dist, distanceToLine(p, e.p0, e.p1));
        const double t = (p - e.p0).dot(d);
        worst_overhang = std::max({worst_overhang, -t, t - (e.p1 - e.p0).norm()});
      }
    }
  }
  EXPECT_EQ(matched, 35);
  EXPECT_LT(worst_angle, 2 * kDeg);
  EXPECT_LT(worst_dist, 0.004);
  std::cout << "[ cube, 1 mm noise, 5 seeds ] worst direction error " << worst_angle / kDeg
            << " deg, worst end-point distance to the edge line " << worst_dist * 1000
            << " mm, worst overhang past an edge end " << worst_overhang * 1000 << " mm\n";
}

TEST(EdgesCube, SegmentsCarryTheirPixelsAndResidual) {
  const CubeView view = cubeView(0.0);
  const EdgeOptions options;
  const EdgeMap edges = detectEdges(view.map, options);
  const std::vector<Segment3> segs = fitSegments(view.map, edges, options);
  ASSERT_GE(segs.size(), 7u);
  const int n = view.map.width() * view.map.height();
  const double tol = options.max_point_distance + 3 * options.noise_sigma;
  for (size_t k = 0; k < segs.size(); ++k) {
    const Segment3& s = segs[k];
    if (k > 0) {
      EXPECT_GE(segs[k - 1].length(), s.length()) << "not sorted longest first";
    }
    EXPECT_LT(s.residual, 0.002);
    EXPECT_GT(s.residual, 0.0);
    EXPECT_GE(static_cast<int>(s.pixels.size()), options.min_support);
    EXPECT_GE(s.length(), options.min_length);
    double ss = 0.0;
    for (int p : s.pixels) {
      ASSERT_GE(p, 0);
      ASSERT_LT(p, n);
      EXPECT_EQ(edges.kind[p], s.kind);
      const Eigen::Vector3d x = view.map.pointCamera(p % view.map.width(), p / view.map.width());
      const double d = distanceToLine(x, s.p0, s.p1);
      EXPECT_LT(d, tol);
      ss += d * d;
      // The end points are the extreme supporting points.
      const double t = (x - s.p0).dot(s.direction());
      EXPECT_GT(t, -1e-9);
      EXPECT_LT(t, s.length() + 1e-9);
    }
    EXPECT_NEAR(s.residual, std::sqrt(ss / s.pixels.size()), 1e-9);
  }
  // Normals are those of the faces: the top face's points up (world), towards the sensor.
  const Eigen::Vector3d up_camera =
      view.camera.pose.linear().transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d top_point = view.camera.pose.inverse() * Eigen::Vector3d(0, 0, 0.1);
  const Eigen::Vector2d px = view.camera.project(top_point);
  const Eigen::Vector3f nrm =
      edges.normals[static_cast<int>(std::lround(px.y())) * view.map.width() +
                    static_cast<int>(std::lround(px.x()))];
  EXPECT_GT(nrm.cast<double>().dot(up_camera), std::cos(0.5 * kDeg));
}

// A camera at height h looking straight down.
CameraModel downCamera(double h) {
  CameraModel camera;
  camera.pose = poseFromXyzRpy(Eigen::Vector3d(0, 0, h), Eigen::Vector3d(kPi, 0, 0));
  return camera;
}

TEST(EdgesJump, TheNearSideIsMarked) {
  const std::vector<SimMesh> meshes = {
      boxMesh(Eigen::Vector3d(0.2, 0.15, 0.1),
              poseFromXyzRpy(Eigen::Vector3d(0.02, 0, 0.05), Eigen::Vector3d(0, 0, 0.4))),
      boxMesh(Eigen::Vector3d(6, 6, 0.02), translation(0, 0, -0.01))};
  RangeSimOptions sim;
  sim.noise_sigma = 0.001;
  const DepthMap map = RangeFinderSim(meshes).render(downCamera(1.0), sim);
  const EdgeOptions options;
  const EdgeMap edges = detectEdges(map, options);
  int jumps = 0;
  for (int v = 1; v + 1 < map.height(); ++v) {
    for (int u = 1; u + 1 < map.width(); ++u) {
      if (edges.at(u, v) != EdgeKind::Jump) continue;
      ++jumps;
      EXPECT_NEAR(map.at(u, v), 0.9, 0.005) << "a jump pixel off the box top at " << u << "," << v;
      const int nbr[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
      bool has_far = false;
      for (const auto& o : nbr) {
        const float z = map.at(u + o[0], v + o[1]);
        const double thr =
            options.jump_absolute + options.jump_relative * std::min(z, map.at(u, v));
        if (z - map.at(u, v) > thr) has_far = true;
        EXPECT_FALSE(map.at(u, v) - z > thr) << "a nearer neighbour across the jump";
      }
      EXPECT_TRUE(has_far);
    }
  }
  // The outline of the top face, 0.7 m of it, at 525 / 0.9 pixels per metre.
  EXPECT_GT(jumps, 0.8 * 0.7 * 525 / 0.9);
  EXPECT_LT(jumps, 1.6 * 0.7 * 525 / 0.9);
  // The four outline edges come out as jump segments on the box top.
  int jump_segments = 0;
  for (const Segment3& s : fitSegments(map, edges, options)) {
    if (s.kind != EdgeKind::Jump) continue;
    ++jump_segments;
    EXPECT_NEAR(s.p0.z(), 0.9, 0.004);
    EXPECT_NEAR(s.p1.z(), 0.9, 0.004);
    EXPECT_GT(s.length(), 0.12);
  }
  EXPECT_EQ(jump_segments, 4);
}

TEST(EdgesJump, AFaceSeenEdgeOnWithoutReturnsStillEndsInAJump) {
  // The top of a tall part at 1.0 m, then 7 columns without return (its side, seen edge-on,
  // returns nothing), then the table at 1.1 m: the top's last column is the outline.
  DepthMap map(downCamera(1.1));
  for (int v = 0; v < map.height(); ++v) {
    for (int u = 0; u < map.width(); ++u) {
      if (u < 300) map.at(u, v) = 1.0f;
      if (u >= 307) map.at(u, v) = 1.1f;
    }
  }
  EdgeOptions options;
  const EdgeMap edges = detectEdges(map, options);
  for (int v = 10; v < map.height() - 10; v += 50) {
    EXPECT_EQ(edges.at(299, v), EdgeKind::Jump) << "row " << v;
    EXPECT_EQ(edges.at(307, v), EdgeKind::None) << "row " << v << ": the far side";
  }
  // A gap longer than jump_gap_px joins nothing: the side may just be a surface turning away.
  options.jump_gap_px = 6;
  EXPECT_EQ(detectEdges(map, options).at(299, 100), EdgeKind::None);
}

TEST(EdgesJump, TheTwoSidesOfAThinStripAreNotMergedAcrossIt) {
  // A strip 8 mm wide and 10 cm long seen from 1 m: its two long outlines are parallel and,
  // with 2 mm noise, within the merge tolerance of each other in space, but 4 pixels apart
  // in the image. Merged, the line would run across the strip at atan(8 / 100) = 4.6 degrees
  // (it did for 3 of these 5 seeds).
  const double yaw = 0.4;
  for (uint64_t seed : {1, 2, 3, 4, 5}) {
    const std::vector<SimMesh> meshes = {
        boxMesh(Eigen::Vector3d(0.1, 0.008, 0.03),
                poseFromXyzRpy(Eigen::Vector3d(0.02, 0, 0.015), Eigen::Vector3d(0, 0, yaw))),
        boxMesh(Eigen::Vector3d(6, 6, 0.02), translation(0, 0, -0.01))};
    RangeSimOptions sim;
    sim.noise_sigma = 0.002;
    sim.seed = seed;
    const CameraModel camera = downCamera(1.0);
    const DepthMap map = RangeFinderSim(meshes).render(camera, sim);
    EdgeOptions options;
    options.noise_sigma = 0.002;
    options.jump_gap_px = 4;
    int long_jumps = 0;
    for (const Segment3& s : extractSegments(map, options)) {
      if (s.kind != EdgeKind::Jump || s.length() < 0.05) continue;
      ++long_jumps;
      const Eigen::Vector3d d = camera.pose.linear() * s.direction();
      const double angle = std::abs(std::remainder(std::atan2(d.y(), d.x()) - yaw, kPi));
      EXPECT_LT(angle, 1.5 * kDeg)
          << "seed " << seed << ": a " << 1000 * s.length() << " mm segment across the strip";
    }
    // At least one of the long sides comes out as a segment of its own (the other may be
    // broken into pieces shorter than 5 cm by the noise).
    EXPECT_GE(long_jumps, 1) << "seed " << seed;
  }
}

TEST(EdgesStep, AThinPlateOnTheTableGivesItsOutline) {
  // A plate 8 mm thick lying on the table 1.1 m below the sensor: its rim is a depth step far
  // below the jump threshold there (6 mm + 1 % of the depth, 17 mm); the planes fitted on
  // either side find it.
  const Pose plate_pose =
      poseFromXyzRpy(Eigen::Vector3d(0.01, -0.02, 0.004), Eigen::Vector3d(0, 0, 0.3));
  const Eigen::Vector3d plate_size(0.06, 0.04, 0.008);
  const std::vector<SimMesh> meshes = {
      boxMesh(plate_size, plate_pose),
      boxMesh(Eigen::Vector3d(6, 6, 0.02), translation(0, 0, -0.01))};
  const Polyhedron plate_world = Polyhedron::box(plate_size).transformed(plate_pose);
  const CameraModel camera = downCamera(1.1);
  const Pose to_camera = camera.pose.inverse();
  std::vector<TrueEdge> rim;  // the edges of the top face
  for (const Edge& e : plate_world.edges()) {
    if (e.p0.z() < 0.007 || e.p1.z() < 0.007) continue;
    TrueEdge t;
    t.p0 = to_camera * e.p0;
    t.p1 = to_camera * e.p1;
    t.kind = EdgeKind::Jump;
    rim.push_back(t);
  }
  ASSERT_EQ(rim.size(), 4u);
  EdgeOptions without_steps;
  without_steps.step_min = 1.0;
  for (double noise : {0.0005, 0.001}) {
    for (uint64_t seed : {1, 2, 3}) {
      RangeSimOptions sim;
      sim.noise_sigma = noise;
      sim.seed = seed;
      const DepthMap map = RangeFinderSim(meshes).render(camera, sim);
      const std::string what = "noise " + std::to_string(noise) + " seed " + std::to_string(seed);
      const std::vector<Segment3> segs = extractSegments(map);
      for (const TrueEdge& e : rim) {
        int matches = 0;
        for (const Segment3& s : segs) {
          if (s.kind == EdgeKind::Jump && onEdge(s, e, 5 * kDeg, 0.004)) ++matches;
        }
        EXPECT_GE(matches, 1) << what << ": no segment on the rim edge " << e.p0.transpose()
                              << " -> " << e.p1.transpose();
      }
      // No step on the table away from the plate.
      for (const Segment3& s : segs) {
        if (s.kind != EdgeKind::Jump) continue;
        EXPECT_LT(distanceToBox(camera.pose * s.p0, plate_world.bounds()), 0.01) << what;
        EXPECT_LT(distanceToBox(camera.pose * s.p1, plate_world.bounds()), 0.01) << what;
      }
      // Without the steps, the rim gives no jump at all.
      for (const Segment3& s : extractSegments(map, without_steps))
        EXPECT_NE(s.kind, EdgeKind::Jump) << what;
    }
  }
}

TEST(EdgesJump, NoReturnBesideAReturnIsNoEdge) {
  // A plane at 1 m with holes: a one-pixel-wide dropout stripe, a block of no return, and
  // scattered dropouts. Losing returns is not a discontinuity of the surface.
  DepthMap map(CameraModel{});
  for (int v = 0; v < map.height(); ++v) {
    for (int u = 0; u < map.width(); ++u) map.at(u, v) = 1.0f + 0.0002f * u;
  }
  for (int v = 0; v < map.height(); ++v) map.at(300, v) = 0.0f;
  for (int v = 100; v < 200; ++v) {
    for (int u = 400; u < 500; ++u) map.at(u, v) = 0.0f;
  }
  for (int k = 0; k < 3000; ++k) map.at((k * 7919) % 640, (k * 104729) % 480) = 0.0f;
  const EdgeMap edges = detectEdges(map);
  EXPECT_EQ(std::count(edges.kind.begin(), edges.kind.end(), EdgeKind::None),
            static_cast<long>(edges.kind.size()));
  EXPECT_TRUE(extractSegments(map).empty());
}

TEST(EdgesDeterminism, TheSameMapGivesTheSameSegments) {
  const CubeView view = cubeView(0.001, 11);
  const std::vector<Segment3> a = extractSegments(view.map);
  DepthMap copy = view.map;
  const std::vector<Segment3> b = fitSegments(copy, detectEdges(copy));
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].kind, b[k].kind);
    EXPECT_EQ(a[k].pixels, b[k].pixels);
    EXPECT_EQ(a[k].p0, b[k].p0);
    EXPECT_EQ(a[k].p1, b[k].p1);
    EXPECT_EQ(a[k].residual, b[k].residual);
  }
}

// The edges detected into a reused map are those detected into a fresh one, whatever the
// size of the map it held before.
TEST(EdgesDeterminism, AReusedEdgeMapGivesWhatAFreshOneDoes) {
  const CubeView view = cubeView(0.001, 11);
  CameraModel small = view.map.camera();
  small.width = 320;
  small.height = 200;
  DepthMap other(small);
  for (int v = 0; v < small.height; ++v) {
    for (int u = 0; u < small.width; ++u) other.at(u, v) = view.map.at(u + 160, v + 140);
  }
  EdgeMap reused;
  for (const DepthMap* map : {&view.map, static_cast<const DepthMap*>(&other), &view.map}) {
    detectEdges(*map, EdgeOptions{}, reused);
    const EdgeMap fresh = detectEdges(*map);
    EXPECT_EQ(reused.width, fresh.width);
    EXPECT_EQ(reused.height, fresh.height);
    EXPECT_EQ(reused.kind, fresh.kind);
    ASSERT_EQ(reused.normals.size(), fresh.normals.size());
    EXPECT_TRUE(
        std::equal(reused.normals.begin(), reused.normals.end(), fresh.normals.begin(),
                   [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return a == b; }));
  }
}

TEST(EdgesInput, MapsWithoutPixelsAndBadValuesAreRejected) {
  CameraModel empty;
  empty.width = 0;
  empty.height = 0;
  test::expectError([&] { detectEdges(DepthMap(empty)); }, "depth map", "size", "no pixels");
  test::expectError([&] { extractSegments(DepthMap(empty)); }, "depth map", "size", "no pixels");
  // A map whose depth array does not match its camera.
  DepthMap wrong(CameraModel{});
  wrong.data().resize(100);
  test::expectError([&] { detectEdges(wrong); }, "depth map", "size", "holds 100 depths");
  DepthMap with_nan(CameraModel{});
  with_nan.at(5, 7) = std::nanf("");
  test::expectError([&] { detectEdges(with_nan); }, "depth map", "depth", "(5, 7)");
  EdgeOptions bad;
  bad.normal_window = 0;
  test::expectError([&] { detectEdges(DepthMap(CameraModel{}), bad); }, "EdgeOptions",
                    "normal_window", "got 0");
}

TEST(EdgesInput, AMapWithoutReturnsGivesNoEdges) {
  // All pixels without return: a valid (if useless) map, so an empty result, not an error.
  const DepthMap map{CameraModel{}};
  const EdgeMap edges = detectEdges(map);
  EXPECT_EQ(edges.width, 640);
  EXPECT_EQ(edges.height, 480);
  EXPECT_EQ(std::count(edges.kind.begin(), edges.kind.end(), EdgeKind::None), 640 * 480);
  EXPECT_TRUE(extractSegments(map).empty());
  // Maps smaller than a normal window are valid too.
  for (const auto& size : {std::pair<int, int>{1, 1}, {3, 2}, {6, 5}}) {
    CameraModel tiny;
    tiny.width = size.first;
    tiny.height = size.second;
    DepthMap small(tiny);
    for (size_t k = 0; k < small.data().size(); ++k) small.data()[k] = 1.0f + 0.1f * (k % 2);
    EXPECT_TRUE(extractSegments(small).empty()) << size.first << " x " << size.second;
  }
}

TEST(EdgesNoise, NoiseAloneGivesNoLongSegments) {
  // Uniform random depths: every pixel differs from its neighbours, nothing is straight.
  DepthMap random_map{CameraModel{}};
  uint64_t state = 12345;
  for (float& z : random_map.data()) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    z = 0.5f + 1.5f * static_cast<float>((state >> 11) * (1.0 / 9007199254740992.0));
  }
  for (const Segment3& s : extractSegments(random_map)) EXPECT_LT(s.length(), 0.03);
  EXPECT_LE(extractSegments(random_map).size(), 3u);
  // A flat table under 1 mm noise (and under 2 mm with options for it): no segment at all.
  const RangeFinderSim table_sim({boxMesh(Eigen::Vector3d(6, 6, 0.02), translation(0, 0, -0.01))});
  RangeSimOptions sim;
  sim.noise_sigma = 0.001;
  const DepthMap table = table_sim.render(downCamera(1.1), sim);
  EXPECT_TRUE(extractSegments(table).empty());
  sim.noise_sigma = 0.002;
  EdgeOptions noisy;
  noisy.noise_sigma = 0.002;
  noisy.normal_window = 3;
  EXPECT_TRUE(extractSegments(table_sim.render(downCamera(1.1), sim), noisy).empty());
  // A one-pixel-wide stripe of noise spikes (a scratch of bad returns) on the table: no segment
  // longer than a few centimetres follows it.
  DepthMap scratched = table;
  for (int v = 0; v < scratched.height(); ++v) {
    if (v % 2 == 0) scratched.at(200, v) -= 0.05f;
  }
  for (const Segment3& s : extractSegments(scratched)) EXPECT_LT(s.length(), 0.03);
}

TEST(EdgesFigure1, PartAOutlineIsFound) {
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  const CameraModel camera = CameraModel::fromRangeFinder(scene.range_finder);
  const Body& a = scene.body("A");
  const Polyhedron a_world = a.geometry->transformed(a.pose);
  const Pose to_camera = camera.pose.inverse();
  std::vector<TrueEdge> edges;
  for (const Edge& e : a_world.edges()) {
    TrueEdge t;
    t.p0 = to_camera * e.p0;
    t.p1 = to_camera * e.p1;
    edges.push_back(t);
  }
  const RangeFinderSim sim(scene);
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    RangeSimOptions options;
    options.noise_sigma = 0.001;
    options.seed = seed;
    const std::vector<Segment3> segs = extractSegments(sim.render(camera, options));
    // Distinct edges of A found (an edge seen as two pieces counts once).
    std::set<size_t> found, found_jump;
    for (const Segment3& s : segs) {
      for (size_t k = 0; k < edges.size(); ++k) {
        // Short edges (2-3 cm at 1.1 m, 1 mm noise) are off in direction by a few degrees
        // while their end points stay within a few millimetres of the edge; a chain that
        // turns a corner onto a much shorter edge (the chamfer's end, 5 pixels) may keep up
        // to 3 pixels (6 mm) of it.
        if (onEdge(s, edges[k], 10 * kDeg, 0.006)) {
          found.insert(k);
          if (s.kind == EdgeKind::Jump) found_jump.insert(k);
          break;
        }
      }
    }
    const int on_a = static_cast<int>(found.size());
    const int on_a_jump = static_cast<int>(found_jump.size());
    std::cout << "[ figure 1, seed " << seed << " ] " << segs.size() << " segments, " << on_a
              << " on part A (" << on_a_jump << " jump)\n";
    // Seen from above, A (6 x 4 cm, 4.8 cm high) shows five edges of 3 cm or more: the top
    // face's outline (3, jumps), the chamfer's outer edge (jump) and the top-chamfer crease
    // (45 degrees over a chamfer 5 pixels wide: weak). At least four must be found.
    EXPECT_GE(on_a, 4) << "seed " << seed;
    EXPECT_GE(on_a_jump, 4) << "seed " << seed;
  }
}

}  // namespace
}  // namespace handey
