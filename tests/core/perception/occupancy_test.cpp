// The occupancy model of what the range finder saw: the clutter and its shadow are covered
// with the padding, the located part, the modelled bodies and the open table are not, noise is
// not clutter, unseen space in the V-area is occupied, and bad options are refused.

#include "core/perception/occupancy.hpp"

#include <gtest/gtest.h>

#include <random>

#include "core/common/error.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

bool inside(const SensedOccupancy& s, const Eigen::Vector3d& p, double margin = 0.0) {
  for (const auto& b : s.boxes) {
    if ((p.array() >= b.head<3>().array() + margin).all() &&
        (p.array() <= b.tail<3>().array() - margin).all()) {
      return true;
    }
  }
  return false;
}

DepthMap render(const Scene& scene, uint64_t seed = 1) {
  RangeSimOptions sim;
  sim.seed = seed;
  return renderDepth(scene, CameraModel::fromRangeFinder(scene.range_finder), sim);
}

OccupancyOptions optionsFor(const Scene& scene, const std::string& part = "A") {
  OccupancyOptions o;
  o.noise_sigma = scene.range_finder.noise_sigma;
  if (!part.empty()) o.located = {part};
  return o;
}

// Points on the surface of a body (its vertices and points across its triangles), world.
std::vector<Eigen::Vector3d> surfaceSamples(const Body& body, int per_triangle = 12) {
  std::vector<Eigen::Vector3d> out;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Polyhedron& poly = *body.geometry;
  for (const Eigen::Vector3i& t : poly.triangles()) {
    const Eigen::Vector3d a = poly.vertices()[t[0]], b = poly.vertices()[t[1]],
                          c = poly.vertices()[t[2]];
    for (int k = 0; k < per_triangle; ++k) {
      double r1 = u(rng), r2 = u(rng);
      if (r1 + r2 > 1.0) r1 = 1.0 - r1, r2 = 1.0 - r2;
      out.push_back(body.pose * (a + r1 * (b - a) + r2 * (c - a)));
    }
  }
  return out;
}

// Points strictly inside a body, 1 mm in from its vertices towards its centre.
std::vector<Eigen::Vector3d> innerPoints(const Body& body) {
  const Polyhedron& poly = *body.geometry;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : poly.vertices()) centre += v;
  centre /= static_cast<double>(poly.vertices().size());
  std::vector<Eigen::Vector3d> out{body.pose * centre};
  for (const Eigen::Vector3d& v : poly.vertices()) {
    out.push_back(body.pose * (v + 0.002 * (centre - v).normalized()));
  }
  return out;
}

TEST(Occupancy, TheClutterIsCoveredWithItsPaddingAndThePartsAndTheTableAreNot) {
  const Scene scene = figure1();
  const DepthMap map = render(scene);
  const SensedOccupancy s = buildOccupancy(map, scene, optionsFor(scene));
  EXPECT_TRUE(s.note.empty()) << s.note;
  EXPECT_GT(s.clutter_pixels, 500);
  EXPECT_EQ(s.unseen_columns, 0);
  EXPECT_FALSE(s.policy.empty());
  ASSERT_FALSE(s.boxes.empty());
  for (const Body& b : scene.bodies()) {
    if (b.role != BodyRole::Clutter) continue;
    int covered = 0, samples = 0;
    for (const Eigen::Vector3d& p : surfaceSamples(b)) {
      if (p.z() < 0.001) continue;  // its base on the table
      ++samples;
      // Everything the clutter is, and a margin of most of the padding around it.
      covered += inside(s, p, 0.0) && inside(s, p + Eigen::Vector3d(0.003, 0.0, 0.0)) &&
                 inside(s, p - Eigen::Vector3d(0.003, 0.0, 0.0)) &&
                 inside(s, p + Eigen::Vector3d(0.0, 0.003, 0.0)) &&
                 inside(s, p - Eigen::Vector3d(0.0, 0.003, 0.0)) &&
                 inside(s, p + Eigen::Vector3d(0.0, 0.0, 0.003));
    }
    EXPECT_EQ(covered, samples) << b.name;
  }
  for (const char* name : {"A", "B"}) {
    for (const Eigen::Vector3d& p : innerPoints(scene.body(name))) {
      EXPECT_FALSE(inside(s, p)) << name << " at " << p.transpose();
    }
  }
  // The open table of the V-area, away from the clutter: free.
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(0.45, -0.18, 0.01), Eigen::Vector3d(0.65, 0.18, 0.01),
        Eigen::Vector3d(0.40, 0.0, 0.05)}) {
    EXPECT_FALSE(inside(s, p)) << p.transpose();
  }
  // Nothing is below the table.
  for (const auto& b : s.boxes) EXPECT_GE(b[2], scene.v_area.min.z() - 1e-12);
}

TEST(Occupancy, WithoutClutterThereIsNothingAndNoiseIsNotClutter) {
  Scene scene = figure1();
  for (const char* name : {"clutter_1", "clutter_2", "clutter_3"}) scene.removeBody(name);
  DepthMap map = render(scene);
  SensedOccupancy s = buildOccupancy(map, scene, optionsFor(scene));
  EXPECT_EQ(s.boxes.size(), 0u);
  EXPECT_EQ(s.clutter_pixels, 0);
  // Forty scattered returns 3 cm too near (speckle) are noise: no clutter neighbours.
  std::mt19937 rng(5);
  const CameraModel& camera = map.camera();
  std::uniform_int_distribution<int> u(220, 420), v(140, 340);
  for (int k = 0; k < 40; ++k) {
    float& d = map.at(u(rng), v(rng));
    if (d > 0.0f) d -= 0.03f;
  }
  s = buildOccupancy(map, scene, optionsFor(scene));
  EXPECT_EQ(s.boxes.size(), 0u);
  // A 5 x 5 pixel patch 3 cm above the table is something: boxes cover it.
  const Eigen::Vector3d spot(0.62, -0.15, 0.0);
  const Eigen::Vector2d uv = camera.project(camera.pose.inverse() * spot);
  for (int dv = -2; dv <= 2; ++dv) {
    for (int du = -2; du <= 2; ++du) {
      map.at(static_cast<int>(uv.x()) + du, static_cast<int>(uv.y()) + dv) -= 0.03f;
    }
  }
  s = buildOccupancy(map, scene, optionsFor(scene));
  EXPECT_FALSE(s.boxes.empty());
  EXPECT_TRUE(inside(s, spot + Eigen::Vector3d(0.0, 0.0, 0.015)));
}

TEST(Occupancy, TheShadowBehindTallClutterIsOccupiedAndAHoleInTheMapIsUnseen) {
  Scene scene = figure1();
  for (const char* name : {"clutter_1", "clutter_2", "clutter_3"}) scene.removeBody(name);
  // A tall box near the V-area's edge, well off the sensor's axis: its far side is hidden.
  test::addBox(scene, "tall", BodyRole::Clutter, {0.03, 0.03, 0.2},
               test::translation(0.66, 0.15, 0.1));
  DepthMap map = render(scene);
  const CameraModel& camera = map.camera();
  // The ray grazing the box's top far corner meets the table behind it: in its shadow.
  const Eigen::Vector3d corner(0.675, 0.165, 0.2);
  const Eigen::Vector3d eye = camera.pose.translation();
  const Eigen::Vector3d dir = (corner - eye).normalized();
  const Eigen::Vector3d behind = corner + dir * (0.9 * (corner.z() / -dir.z()));  // 2 cm up
  ASSERT_GT(behind.z(), 0.01);
  ASSERT_GT((behind - corner).head<2>().norm(), 0.01);
  // A patch of 30 x 30 pixels without return in the V-area, where the table is.
  const Eigen::Vector3d hole(0.45, -0.1, 0.0);
  const Eigen::Vector2d uv = camera.project(camera.pose.inverse() * hole);
  for (int dv = -15; dv <= 15; ++dv) {
    for (int du = -15; du <= 15; ++du) {
      map.at(static_cast<int>(uv.x()) + du, static_cast<int>(uv.y()) + dv) = 0.0f;
    }
  }
  const SensedOccupancy s = buildOccupancy(map, scene, optionsFor(scene));
  EXPECT_TRUE(inside(s, behind)) << behind.transpose();
  EXPECT_TRUE(inside(s, corner));
  // The hole is occupied from the table to the V-area's top.
  EXPECT_TRUE(inside(s, hole + Eigen::Vector3d(0.0, 0.0, 0.01)));
  EXPECT_TRUE(inside(s, hole + Eigen::Vector3d(0.0, 0.0, scene.v_area.max.z() - 0.01)));
  // A single dropout is no evidence of anything.
  Scene open = figure1();
  for (const char* name : {"clutter_1", "clutter_2", "clutter_3"}) open.removeBody(name);
  DepthMap dotted = render(open);
  for (int k = 0; k < 50; ++k) dotted.at(200 + 4 * k, 240) = 0.0f;
  EXPECT_TRUE(buildOccupancy(dotted, open, optionsFor(open)).boxes.empty());
}

TEST(Occupancy, TheSideOfABoxSeenEdgeOnIsNotUnseenUpToTheVAreasTop) {
  // A tall box near the sensor's axis: its side facing the axis is seen at more than 80
  // degrees from its normal and gives a band of pixels without return, wider than twice the
  // fill radius.
  Scene scene = figure1();
  for (const char* name : {"clutter_1", "clutter_2", "clutter_3"}) scene.removeBody(name);
  test::addBox(scene, "box", BodyRole::Clutter, {0.03, 0.03, 0.12},
               test::translation(0.53, 0.12, 0.06));
  const DepthMap map = render(scene);
  int none = 0;
  const CameraModel& camera = map.camera();
  for (double y = 0.1001; y < 0.1049; y += 0.0002) {
    const Eigen::Vector2d uv =
        camera.project(camera.pose.inverse() * Eigen::Vector3d(0.53, y, 0.04));
    none +=
        map.at(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y()))) == 0.0f
            ? 1
            : 0;
  }
  ASSERT_GT(none, 0) << "the box's side gives returns: the test sees no gap";
  const SensedOccupancy s = buildOccupancy(map, scene, optionsFor(scene));
  EXPECT_EQ(s.unseen_columns, 0);
  // Nothing stands above the box's top (and its padding) beside it, in the gap or elsewhere.
  for (const auto& b : s.boxes) EXPECT_LE(b[5], 0.12 + 0.006 + 0.0051) << b.transpose();
  // The box itself is covered.
  EXPECT_TRUE(inside(s, Eigen::Vector3d(0.53, 0.12, 0.11)));
  EXPECT_TRUE(inside(s, Eigen::Vector3d(0.53, 0.106, 0.06)));
  // Without the gap rule the band would be unseen, occupied up to the V-area's top.
  OccupancyOptions no_gaps = optionsFor(scene);
  no_gaps.gap_radius = 0;
  const SensedOccupancy strict = buildOccupancy(map, scene, no_gaps);
  EXPECT_GT(strict.unseen_columns, 0);
  bool tall = false;
  for (const auto& b : strict.boxes) tall = tall || b[5] > scene.v_area.max.z() - 0.01;
  EXPECT_TRUE(tall);
}

TEST(Occupancy, TheVAreaBeyondTheImageIsOccupied) {
  Scene scene = figure1();
  for (const char* name : {"clutter_1", "clutter_2", "clutter_3"}) scene.removeBody(name);
  const DepthMap map = render(scene);
  // Stretch the V-area 1.5 m along y: its ends lie outside the image.
  scene.v_area.min.y() = -1.5;
  scene.v_area.max.y() = 1.5;
  const SensedOccupancy s = buildOccupancy(map, scene, optionsFor(scene));
  EXPECT_GT(s.unseen_columns, 100);
  EXPECT_TRUE(inside(s, Eigen::Vector3d(0.5, 1.4, 0.1)));
  EXPECT_TRUE(inside(s, Eigen::Vector3d(0.5, -1.4, 0.1)));
  EXPECT_FALSE(inside(s, Eigen::Vector3d(0.5, -0.15, 0.05)));
}

TEST(Occupancy, APartLocatedAFewMillimetresOffIsStillThePart) {
  Scene scene = figure1();
  const DepthMap map = render(scene);
  Scene believed = scene;
  Pose off = scene.body("A").pose;
  off.translation() += Eigen::Vector3d(0.003, -0.002, 0.0);
  off.linear() =
      off.linear() * Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  believed.setPose("A", off);
  const SensedOccupancy s = buildOccupancy(map, believed, optionsFor(believed));
  for (const Eigen::Vector3d& p : innerPoints(scene.body("A"))) {
    EXPECT_FALSE(inside(s, p)) << p.transpose();
  }
  // Without telling it A was located, A's true rim is unexplained: clutter.
  const SensedOccupancy blind = buildOccupancy(map, believed, optionsFor(believed, ""));
  EXPECT_GT(blind.clutter_pixels, s.clutter_pixels);
}

TEST(Occupancy, AnEmptyVAreaOrBadOptionsAreSaid) {
  Scene scene = figure1();
  const DepthMap map = render(scene);
  Scene flat = scene;
  flat.v_area.max = flat.v_area.min;
  const SensedOccupancy s = buildOccupancy(map, flat, optionsFor(flat));
  EXPECT_TRUE(s.boxes.empty());
  EXPECT_NE(s.note.find("V-area is empty"), std::string::npos) << s.note;
  OccupancyOptions bad = optionsFor(scene);
  bad.cell = 0.0;
  test::expectError([&] { buildOccupancy(map, scene, bad); }, "", "occupancy.cell", "between");
  bad = optionsFor(scene);
  bad.padding = NAN;
  test::expectError([&] { buildOccupancy(map, scene, bad); }, "", "occupancy.padding", "between");
  bad = optionsFor(scene);
  bad.located = {"no_such_part"};
  test::expectError([&] { buildOccupancy(map, scene, bad); }, scene.source, "body", "no_such_part");
}

}  // namespace
}  // namespace handey
