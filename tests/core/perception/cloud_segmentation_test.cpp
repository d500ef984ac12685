// Support plane, model-free object segmentation and box fitting on rendered depth maps with a
// known layout (stacked and touching boxes, a cylinder), and the PCD per-point field reader.
#include "core/perception/cloud_segmentation.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <random>

#include "core/common/error.hpp"
#include "core/perception/box_fit.hpp"
#include "core/perception/depth_io.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

Pose at(double x, double y, double z, double yaw = 0.0) {
  Pose pose = Pose::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

SimMesh solid(const Polyhedron& shape, const Pose& pose) {
  return {std::make_shared<const Polyhedron>(shape), pose, false};
}

// A camera 0.9 m from the table's centre, looking down at 50 degrees (a Kinect-like view).
CameraModel tableCamera() {
  CameraModel camera;
  camera.width = 320, camera.height = 240;
  camera.fx = camera.fy = 262.5, camera.cx = 159.5, camera.cy = 119.5;
  camera.min_range = 0.2, camera.max_range = 3.0;
  const Eigen::Vector3d eye(0.0, -0.58, 0.69), target(0.0, 0.0, 0.0);
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  camera.pose.linear().col(0) = x;
  camera.pose.linear().col(1) = y;
  camera.pose.linear().col(2) = z;
  camera.pose.translation() = eye;
  return camera;
}

// Table top at z = 0 (a thin slab); the objects are given by the caller.
struct Layout {
  std::vector<SimMesh> meshes;
  DepthMap render(double noise = 0.001) const {
    RangeSimOptions options;
    options.noise_sigma = noise;
    options.seed = 7;
    return RangeFinderSim(meshes, noise).render(tableCamera(), options);
  }
};

Layout table() {
  Layout layout;
  layout.meshes.push_back(solid(Polyhedron::box({1.2, 1.2, 0.02}), at(0, 0, -0.01)));
  return layout;
}

// Which found object covers most of the pixels where `body` alone is the nearest surface.
int objectOf(const Segmentation& seg, const DepthMap& with, const DepthMap& without, int* pixels) {
  std::vector<int> votes(seg.objects.size() + 1, 0);
  *pixels = 0;
  for (std::size_t i = 0; i < with.data().size(); ++i) {
    if (with.data()[i] > 0 && std::abs(with.data()[i] - without.data()[i]) > 0.003f) {
      ++*pixels;
      ++votes[seg.label[i] + 1];
    }
  }
  const auto best = std::max_element(votes.begin() + 1, votes.end());
  return *best * 2 > *pixels ? static_cast<int>(best - votes.begin()) - 1 : -1;
}

TEST(CloudSegmentation, SupportPlaneOfATableIsFoundAndFacesTheSensor) {
  Layout layout = table();
  layout.meshes.push_back(solid(Polyhedron::box({0.10, 0.08, 0.12}), at(0.05, 0.02, 0.06)));
  const DepthMap map = layout.render();
  const SupportPlane plane = findSupportPlane(map);
  ASSERT_TRUE(plane.found);
  EXPECT_NEAR(plane.normal.z(), 1.0, 1e-3);  // the table's up, towards the sensor above it
  EXPECT_NEAR(plane.offset, 0.0, 1e-3);
  EXPECT_LT(plane.rms, 0.002);
  // Nearly every table pixel is an inlier, no pixel of the box's top is.
  int table_pixels = 0, table_inliers = 0;
  std::vector<char> inlier(map.data().size(), 0);
  for (int i : plane.inliers) inlier[i] = 1;
  for (int v = 0; v < map.height(); ++v) {
    for (int u = 0; u < map.width(); ++u) {
      if (!map.valid(u, v)) continue;
      const Eigen::Vector3d p = map.pointWorld(u, v);
      if (std::abs(p.z()) < 0.004) ++table_pixels, table_inliers += inlier[v * map.width() + u];
      if (p.z() > 0.11) {
        EXPECT_FALSE(inlier[v * map.width() + u]);
      }
    }
  }
  EXPECT_GT(table_inliers, 0.99 * table_pixels);
  // Seeded: the same answer twice.
  const SupportPlane again = findSupportPlane(map);
  EXPECT_EQ(again.inliers, plane.inliers);
  EXPECT_EQ(again.normal, plane.normal);
}

TEST(CloudSegmentation, StackedAndTouchingBoxesComeApart) {
  Layout layout = table();
  const Polyhedron low = Polyhedron::box({0.16, 0.12, 0.06});
  const Polyhedron high = Polyhedron::box({0.07, 0.05, 0.10});
  const Polyhedron side = Polyhedron::box({0.08, 0.10, 0.14});
  const std::vector<SimMesh> bodies = {
      solid(low, at(-0.05, 0.0, 0.03, 0.3)),
      solid(high, at(-0.05, 0.01, 0.06 + 0.05, 0.5)),   // stands on the low box
      solid(side, at(0.10 + 0.01, -0.02, 0.07, 0.3))};  // touches the low box's side
  for (const auto& b : bodies) layout.meshes.push_back(b);
  const DepthMap map = layout.render();
  const DepthMap exact = layout.render(0.0);  // the truth masks come from noiseless renders
  const SupportPlane plane = findSupportPlane(map);
  ASSERT_TRUE(plane.found);
  const Segmentation seg = segmentObjects(map, plane);
  EXPECT_EQ(seg.objects.size(), 3u);
  std::vector<int> found;
  for (std::size_t k = 0; k < bodies.size(); ++k) {
    Layout others = table();
    for (std::size_t j = 0; j < bodies.size(); ++j) {
      if (j != k) others.meshes.push_back(bodies[j]);
    }
    int pixels = 0;
    const int object = objectOf(seg, exact, others.render(0.0), &pixels);
    EXPECT_GT(pixels, 300) << "body " << k;
    ASSERT_GE(object, 0) << "body " << k << " has no object of its own";
    found.push_back(object);
    EXPECT_TRUE(seg.objects[object].box_like) << "body " << k;
    // Most of the object is that body.
    EXPECT_GT(static_cast<double>(pixels), 0.8 * seg.objects[object].pixels.size()) << k;
  }
  std::sort(found.begin(), found.end());
  EXPECT_EQ(std::unique(found.begin(), found.end()), found.end()) << "two boxes merged";
}

TEST(CloudSegmentation, CylinderIsOneObjectButNotBoxLike) {
  Layout layout = table();
  layout.meshes.push_back(solid(Polyhedron::cylinder(0.05, 0.15, 48), at(-0.1, 0.0, 0.075)));
  layout.meshes.push_back(solid(Polyhedron::box({0.10, 0.08, 0.12}), at(0.12, 0.02, 0.06, 0.4)));
  const DepthMap map = layout.render();
  const Segmentation seg = segmentObjects(map, findSupportPlane(map));
  ASSERT_EQ(seg.objects.size(), 2u);
  int boxes = 0;
  for (const auto& o : seg.objects) {
    const bool is_cylinder = o.box_min.x() + o.box_max.x() < 0.0;
    EXPECT_EQ(o.box_like, !is_cylinder);
    boxes += o.box_like;
    // Bounds in the world frame: the objects stand on the table.
    EXPECT_GT(o.box_min.z(), -0.001);
  }
  EXPECT_EQ(boxes, 1);
}

TEST(CloudSegmentation, NoPlaneGivesNoObjects) {
  DepthMap map(tableCamera());
  const SupportPlane plane = findSupportPlane(map);
  EXPECT_FALSE(plane.found);
  const Segmentation seg = segmentObjects(map, plane);
  EXPECT_TRUE(seg.objects.empty());
  EXPECT_EQ(seg.label.size(), map.data().size());
}

// Points on the visible faces of a box of the given size at `pose`, seen from `eye`.
std::vector<Eigen::Vector3d> boxSurface(const Eigen::Vector3d& size, const Pose& pose,
                                        const Eigen::Vector3d& eye, double noise) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> gauss(0.0, noise);
  std::vector<Eigen::Vector3d> out;
  const double step = 0.003;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign : {-1, 1}) {
      Eigen::Vector3d normal = Eigen::Vector3d::Zero();
      normal[axis] = sign;
      const Eigen::Vector3d centre = pose * (0.5 * size[axis] * normal);
      if ((pose.linear() * normal).dot(eye - centre) <= 0.0) continue;  // faces away
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      for (double s = -size[a] / 2; s <= size[a] / 2; s += step) {
        for (double t = -size[b] / 2; t <= size[b] / 2; t += step) {
          Eigen::Vector3d local = 0.5 * size[axis] * normal;
          local[a] = s, local[b] = t;
          out.push_back(pose * local + Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
        }
      }
    }
  }
  return out;
}

// The box's size and pose, up to the box's own symmetries (axes may be permuted or flipped).
void expectSameBox(const BoxFit& fit, const Eigen::Vector3d& size, const Pose& pose, double tol) {
  ASSERT_TRUE(fit.ok);
  EXPECT_LT((fit.pose.translation() - pose.translation()).norm(), tol);
  for (int a = 0; a < 3; ++a) {
    // Each fitted axis is parallel to one true axis, of the same extent.
    const Eigen::Vector3d axis = fit.pose.linear().col(a);
    int best = 0;
    for (int b = 1; b < 3; ++b) {
      if (std::abs(axis.dot(pose.linear().col(b))) > std::abs(axis.dot(pose.linear().col(best))))
        best = b;
    }
    EXPECT_GT(std::abs(axis.dot(pose.linear().col(best))), std::cos(0.01)) << a;
    EXPECT_NEAR(fit.size[a], size[best], tol) << a;
  }
  EXPECT_NEAR(fit.pose.linear().determinant(), 1.0, 1e-9);
}

TEST(CloudSegmentationBoxFit, TwoFacesGiveAllThreeSizes) {
  const Eigen::Vector3d size(0.07, 0.095, 0.20);
  Pose pose = at(0.2, -0.1, 0.8, 0.7);
  pose.linear() = pose.linear() * Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()).matrix();
  // From the side: two side faces seen, not the top (eye below the top, beside the corner).
  const Eigen::Vector3d eye = pose * Eigen::Vector3d(0.6, 0.5, 0.0);
  const std::vector<Eigen::Vector3d> points = boxSurface(size, pose, eye, 0.0005);
  BoxFitOptions options;
  options.viewpoint = eye;
  const BoxFit fit = fitBox(points, options);
  EXPECT_EQ(fit.faces, 2);
  EXPECT_GT(fit.explained_fraction, 0.99);
  expectSameBox(fit, size, pose, 0.003);
  // The seen faces are the box's faces: their outward normals face the eye.
  for (std::size_t f = 0; f < fit.face_axis.size(); ++f) {
    const Eigen::Vector3d n = fit.face_sign[f] * fit.pose.linear().col(fit.face_axis[f]);
    EXPECT_GT(n.dot(eye - fit.pose.translation()), 0.0);
  }
}

TEST(CloudSegmentationBoxFit, ThreeFacesAndDeterminism) {
  const Eigen::Vector3d size(0.12, 0.08, 0.05);
  const Pose pose = at(-0.1, 0.3, 0.6, -0.4);
  const Eigen::Vector3d eye = pose * Eigen::Vector3d(0.4, 0.5, 0.6);
  const std::vector<Eigen::Vector3d> points = boxSurface(size, pose, eye, 0.0005);
  const BoxFit fit = fitBox(points);
  EXPECT_EQ(fit.faces, 3);
  expectSameBox(fit, size, pose, 0.002);
  const BoxFit again = fitBox(points);
  EXPECT_EQ(again.pose.matrix(), fit.pose.matrix());
  EXPECT_EQ(fitBox({}).ok, false);
}

TEST(CloudSegmentationIo, ReadPcdFieldKeepsFileOrderAndNamesAMissingField) {
  const std::string dir = test::tempDir();
  const std::string path = dir + "/labels.pcd";
  std::ofstream(path) << "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F U\n"
                         "COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 2\nPOINTS 4\nDATA ascii\n"
                         "0 0 1 1\nnan nan nan 0\n0.1 0 1 20\n0.1 0.1 1 31\n";
  const std::vector<double> labels = readPcdField(path, "label");
  EXPECT_EQ(labels, (std::vector<double>{1, 0, 20, 31}));
  EXPECT_EQ(readPcdField(path, "x").size(), 4u);
  test::expectError([&] { readPcdField(path, "rgba"); }, path, "rgba", "no field 'rgba'");
}

TEST(CloudSegmentationIo, OrganizePointsPutsEachPointOnItsPixel) {
  const CameraModel camera = tableCamera();
  std::vector<Eigen::Vector3d> points;
  for (int v = 10; v < 200; v += 37) {
    for (int u = 5; u < 300; u += 41) {
      points.push_back(camera.pose * camera.unproject(u, v, 0.5 + 0.001 * u));
    }
  }
  std::vector<int> pixel;
  const DepthMap map = organizePoints(points, camera, &pixel);
  EXPECT_EQ(map.validCount(), static_cast<int>(points.size()));
  for (std::size_t k = 0; k < points.size(); ++k) {
    ASSERT_GE(pixel[k], 0);
    const int u = pixel[k] % camera.width, v = pixel[k] / camera.width;
    EXPECT_LT((map.pointWorld(u, v) - points[k]).norm(), 1e-6);
  }
}

}  // namespace
}  // namespace handey
