// pointInPolygon: the even-odd answer away from the boundary (what the grasp planner's own
// crossing test gave), and the boundary counted as the caller asks, for the outer loop and a
// hole alike, in either orientation.

#include "core/geometry/polygon.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace handey {
namespace {

using Vec2 = Eigen::Vector2d;

// The crossing test the grasp planner had: even-odd over every loop.
bool evenOdd(const std::vector<Loop2>& loops, const Vec2& p) {
  bool inside = false;
  for (const auto& loop : loops) {
    const size_t n = loop.size();
    for (size_t i = 0, j = n - 1; i < n; j = i++) {
      const Vec2& a = loop[i];
      const Vec2& b = loop[j];
      if ((a.y() > p.y()) != (b.y() > p.y())) {
        const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
        if (p.x() < x) inside = !inside;
      }
    }
  }
  return inside;
}

double segmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

double boundaryDistance(const std::vector<Loop2>& loops, const Vec2& p) {
  double d = 1e300;
  for (const auto& loop : loops) {
    for (size_t i = 0, j = loop.size() - 1; i < loop.size(); j = i++) {
      d = std::min(d, segmentDistance(p, loop[j], loop[i]));
    }
  }
  return d;
}

// An L-shaped outline (counter-clockwise, as a face outline's outer loop) with a square hole
// (clockwise) and a triangular one.
std::vector<Loop2> lWithHoles() {
  return {{{0, 0}, {4, 0}, {4, 1}, {1, 1}, {1, 4}, {0, 4}},
          {{0.2, 0.2}, {0.2, 0.6}, {0.6, 0.6}, {0.6, 0.2}},
          {{2, 0.3}, {3, 0.5}, {2.5, 0.8}}};
}

TEST(PointInPolygon, AgreesWithEvenOddAwayFromTheBoundary) {
  const std::vector<Loop2> loops = lWithHoles();
  std::mt19937 random(7);
  std::uniform_real_distribution<double> coordinate(-0.5, 4.5);
  int inside = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec2 p(coordinate(random), coordinate(random));
    if (boundaryDistance(loops, p) < 1e-9) continue;
    const bool expected = evenOdd(loops, p);
    inside += expected ? 1 : 0;
    EXPECT_EQ(pointInPolygon(loops, p), expected) << p.transpose();
    EXPECT_EQ(pointInPolygon(loops, p, PolygonBoundary::Inside), expected) << p.transpose();
  }
  EXPECT_GT(inside, 1000);
}

TEST(PointInPolygon, OrientationOfTheLoopsDoesNotMatter) {
  std::vector<Loop2> loops = lWithHoles();
  for (Loop2& loop : loops) std::reverse(loop.begin(), loop.end());
  EXPECT_TRUE(pointInPolygon(loops, Vec2(0.5, 3.0)));
  EXPECT_FALSE(pointInPolygon(loops, Vec2(0.4, 0.4)));  // in the square hole
  EXPECT_FALSE(pointInPolygon(loops, Vec2(2.5, 2.5)));  // in the L's notch
  EXPECT_TRUE(pointInPolygon(loops, Vec2(3.5, 0.5)));
}

TEST(PointInPolygon, TheBoundaryCountsAsTheCallerAsks) {
  const std::vector<Loop2> loops = lWithHoles();
  const std::vector<Vec2> on_boundary = {
      {0, 0},     {2, 0},     {4, 0.5}, {1, 2.5}, {1, 1},  // outer vertices and edges
      {0.2, 0.4}, {0.6, 0.6},                              // the square hole's edge and corner
      {2.5, 0.4}, {3, 0.5}};                               // the triangle's edge and corner
  for (const Vec2& p : on_boundary) {
    EXPECT_FALSE(pointInPolygon(loops, p)) << p.transpose();
    EXPECT_TRUE(pointInPolygon(loops, p, PolygonBoundary::Inside)) << p.transpose();
  }
}

TEST(PointInPolygon, NoOutlineHoldsNothing) {
  EXPECT_FALSE(pointInPolygon({}, Vec2(0, 0), PolygonBoundary::Inside));
  EXPECT_FALSE(pointInPolygon({{{0, 0}, {1, 0}}}, Vec2(0.5, 0), PolygonBoundary::Inside));
}

}  // namespace
}  // namespace handey
