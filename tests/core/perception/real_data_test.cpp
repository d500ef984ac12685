// Real-data checks: the mOSD table scenes (support plane, model-free object
// segmentation, box-like objects) and PCL's milk-carton captures (box fit, localization).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <unordered_map>

#include "core/common/error.hpp"
#include "core/perception/box_fit.hpp"
#include "core/perception/cloud_segmentation.hpp"
#include "core/perception/depth_io.hpp"
#include "core/perception/localizer.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// A mOSD capture as an organized map plus its per-pixel ground-truth label (0 = no point).
struct LabelledMap {
  DepthMap map;
  std::vector<int> label;
};

LabelledMap loadMosd(const std::string& path, const std::string& organized_reference) {
  LabelledMap out;
  const std::vector<double> labels = readPcdField(path, "label");
  bool organized = true;
  try {
    out.map = readPcd(path);
  } catch (const InputError&) {
    organized = false;  // a list of points (HEIGHT 1)
  }
  if (organized) {
    out.label.assign(labels.begin(), labels.end());
    int mismatched = 0;
    for (std::size_t i = 0; i < labels.size(); ++i) {
      mismatched += (out.map.data()[i] > 0.0f) != (out.label[i] != 0);
      if (!(out.map.data()[i] > 0.0f)) out.label[i] = 0;
    }
    EXPECT_EQ(mismatched, 0) << path << ": label 0 marks exactly the points without depth";
    return out;
  }
  const std::vector<Eigen::Vector3f> points = readPcdPoints(path);
  // test43 is stored as a list of its valid points: put them back on the sensor's pixel grid
  // with the intrinsics of an organized capture by the same sensor.
  EXPECT_EQ(points.size(), labels.size()) << path << ": every point of a list cloud is finite";
  const CameraModel camera = readPcd(organized_reference).camera();
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : points) pts.push_back(p.cast<double>());
  std::vector<int> pixel;
  out.map = organizePoints(pts, camera, &pixel);
  out.label.assign(out.map.data().size(), 0);
  for (std::size_t k = 0; k < pts.size(); ++k) {
    if (pixel[k] >= 0) out.label[pixel[k]] = static_cast<int>(labels[k]);
  }
  return out;
}

struct MosdFigures {
  double table_inlier_fraction = 0.0;
  double table_rms = 0.0;
  int label_segments = 0;  // distinct labels >= 20
  int found_objects = 0;
  int found_boxes = 0;
  double min_iou = 1.0;
  std::map<int, double> iou;  // per label
  std::map<int, bool> box_like;
};

MosdFigures evaluate(const std::string& name, const LabelledMap& data) {
  MosdFigures f;
  const SupportPlane plane = findSupportPlane(data.map);
  EXPECT_TRUE(plane.found) << name;
  std::vector<char> inlier(data.label.size(), 0);
  for (int i : plane.inliers) inlier[i] = 1;
  int table = 0, table_in = 0;
  double sq = 0.0;
  for (std::size_t i = 0; i < data.label.size(); ++i) {
    if (data.label[i] < 1 || data.label[i] > 9) continue;
    ++table;
    table_in += inlier[i];
    const double d = plane.height(data.map.pointWorld(static_cast<int>(i) % data.map.width(),
                                                      static_cast<int>(i) / data.map.width()));
    sq += d * d;
  }
  f.table_inlier_fraction = static_cast<double>(table_in) / table;
  f.table_rms = std::sqrt(sq / table);

  const Segmentation seg = segmentObjects(data.map, plane);
  f.found_objects = static_cast<int>(seg.objects.size());
  for (const auto& o : seg.objects) f.found_boxes += o.box_like;
  std::map<int, int> label_size;
  std::map<std::pair<int, int>, int> overlap;
  for (std::size_t i = 0; i < data.label.size(); ++i) {
    if (data.label[i] >= 20) {
      ++label_size[data.label[i]];
      if (seg.label[i] >= 0) ++overlap[{data.label[i], seg.label[i]}];
    }
  }
  f.label_segments = static_cast<int>(label_size.size());
  for (const auto& [l, size] : label_size) {
    double best = 0.0;
    int best_obj = -1;
    for (int k = 0; k < f.found_objects; ++k) {
      const auto it = overlap.find({l, k});
      const int inter = it == overlap.end() ? 0 : it->second;
      const double iou = static_cast<double>(inter) /
                         (size + static_cast<double>(seg.objects[k].pixels.size()) - inter);
      if (iou > best) best = iou, best_obj = k;
    }
    f.iou[l] = best;
    f.box_like[l] = best_obj >= 0 && seg.objects[best_obj].box_like;
    f.min_iou = std::min(f.min_iou, best);
  }
  std::printf("%s: plane n=(%.3f %.3f %.3f) rms %.4f; table labels %d, inliers %.3f, rms %.4f m\n",
              name.c_str(), plane.normal.x(), plane.normal.y(), plane.normal.z(), plane.rms, table,
              f.table_inlier_fraction, f.table_rms);
  std::printf("  %d patches, %d objects (%d box-like) vs %d labelled segments\n", seg.patches,
              f.found_objects, f.found_boxes, f.label_segments);
  for (const auto& [l, iou] : f.iou) {
    std::printf("  label %d (%d px): IoU %.3f box-like %d\n", l, label_size[l], iou,
                static_cast<int>(f.box_like[l]));
  }
  for (int k = 0; k < f.found_objects; ++k) {
    const auto& o = seg.objects[k];
    std::printf("  object %d: %zu px, box faces %d explained %.3f other %.3f size %.3f %.3f %.3f\n",
                k, o.pixels.size(), o.box.faces, o.box.explained_fraction,
                o.box.largest_other_plane, o.box.size.x(), o.box.size.y(), o.box.size.z());
  }
  return f;
}

// Each scene: the table plane holds >= 90 % of the table's labelled points (RMS < 1 cm on
// them); the objects found match the labelled *segments* (distinct labels >= 20, the dataset's
// modified labels: a model-free method cannot know that two disjoint parts, e.g. a box cut in
// two by a can lying in front of it, are one object), each labelled segment overlaps a found
// object with IoU >= 0.8; and the box-like objects are exactly the segments of boxes. Which
// segments are boxes is read off the captures' images (the labels do not say):
//   test0  (boxes):          20, 30 two boxes
//   test16 (stacked boxes):  20, 30, 40 three boxes, one on another
//   test24 (occluded):       20 a Pringles can (not a box) lying in front of a box cut in two: 30,
//   31 test43 (mixed):          40 a small box standing on a cookie tin (20), 50 a cereal box; not
//                            boxes: 30 a hexagonal prism, 60 a cup, 70 stacked cylinders, 80/81
//                            the bowl's outside and (disjoint) inside.
// Figures (this implementation, default options): table inliers 100 % (RMS 1.5-1.8 mm) in all
// four; objects 2/2, 3/3, 3/3, 8/8; smallest IoU 0.977, 0.961, 0.969, 0.930.
void checkScene(const std::string& name, const std::set<int>& box_labels) {
  HANDEY_SHARED_DATA_OR_SKIP(ref, "depth/mosd/test0.pcd");
  HANDEY_SHARED_DATA_OR_SKIP(path, "depth/mosd/" + name + ".pcd");
  const LabelledMap data = loadMosd(path, ref);
  const MosdFigures f = evaluate(name, data);
  EXPECT_GE(f.table_inlier_fraction, 0.9) << name;
  EXPECT_LT(f.table_rms, 0.01) << name;
  EXPECT_EQ(f.found_objects, f.label_segments) << name;
  EXPECT_GE(f.min_iou, 0.8) << name;
  for (const auto& [label, iou] : f.iou) {
    EXPECT_GE(iou, 0.8) << name << " label " << label;
    EXPECT_EQ(f.box_like.at(label), box_labels.count(label) > 0) << name << " label " << label;
  }
  EXPECT_EQ(f.found_boxes, static_cast<int>(box_labels.size())) << name;
}

TEST(RealData, MosdBoxes) { checkScene("test0", {20, 30}); }
TEST(RealData, MosdStackedBoxes) { checkScene("test16", {20, 30, 40}); }
TEST(RealData, MosdOccludedObjects) { checkScene("test24", {30, 31}); }
TEST(RealData, MosdMixedObjects) { checkScene("test43", {40, 50}); }

}  // namespace
}  // namespace handey

namespace handey {
namespace {

// Nearest neighbours by a uniform hash grid (the test links only the core library).
class PointGrid {
 public:
  PointGrid(const std::vector<Eigen::Vector3d>& points, double cell)
      : points_(points), cell_(cell) {
    for (std::size_t i = 0; i < points.size(); ++i) cells_[key(points[i])].push_back(i);
  }
  // Distance to the nearest point within one cell (infinity beyond).
  double nearest(const Eigen::Vector3d& q, Eigen::Vector3d* found = nullptr) const {
    const Eigen::Vector3i c = index(q);
    double best = std::numeric_limits<double>::infinity();
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(pack(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (std::size_t i : it->second) {
            const double d = (points_[i] - q).norm();
            if (d < best) best = d, found ? (void)(*found = points_[i]) : (void)0;
          }
        }
    return best;
  }

 private:
  Eigen::Vector3i index(const Eigen::Vector3d& p) const {
    return (p / cell_).array().floor().cast<int>();
  }
  static long long pack(const Eigen::Vector3i& c) {
    return (static_cast<long long>(c.x() + 100000) * 200000 + (c.y() + 100000)) * 200000 +
           (c.z() + 100000);
  }
  long long key(const Eigen::Vector3d& p) const { return pack(index(p)); }
  const std::vector<Eigen::Vector3d>& points_;
  double cell_;
  std::unordered_map<long long, std::vector<std::size_t>> cells_;
};

std::vector<Eigen::Vector3d> toDouble(const std::vector<Eigen::Vector3f>& in) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : in) out.push_back(p.cast<double>());
  return out;
}

// The rigid motion that carries milk.pcd onto its copy in milk_cartoon_all_small_clorox.pcd
// (both in the files' own coordinates). Recovered once by fitting a box to the model and to
// each segmented scene object, trying the box's axis permutations and flips as starts, and
// point-to-point ICP on nearest neighbours: RMS 5.9e-8 m over all 12575 model points.
Pose milkTruth() {
  Pose truth = Pose::Identity();
  truth.linear() =
      Eigen::Quaterniond(0.992167513, -0.006582762, 0.109580762, 0.059601589).toRotationMatrix();
  truth.translation() = Eigen::Vector3d(-0.158965562, 0.212498082, -0.042125369);
  return truth;
}

TEST(RealData, MilkTruthCarriesTheModelOntoTheScene) {
  HANDEY_SHARED_DATA_OR_SKIP(milk, "depth/pcl_milk/milk.pcd");
  HANDEY_SHARED_DATA_OR_SKIP(scene_path, "depth/pcl_milk/milk_cartoon_all_small_clorox.pcd");
  const std::vector<Eigen::Vector3d> model = toDouble(readPcdPoints(milk));
  const std::vector<Eigen::Vector3d> scene = toDouble(readPcdPoints(scene_path));
  const PointGrid grid(scene, 0.005);
  const Pose truth = milkTruth();
  double sq = 0.0, sq_off = 0.0;
  Pose off = truth;
  off.translation() += Eigen::Vector3d(0.002, 0.0, 0.0);  // 2 mm away: clearly worse
  for (const auto& p : model) {
    const double d = grid.nearest(truth * p);
    sq += d * d;
    const double e = std::min(grid.nearest(off * p), 0.01);
    sq_off += e * e;
  }
  const double rms = std::sqrt(sq / model.size());
  std::printf("milk truth: RMS of moved model points to the scene %.3g m\n", rms);
  EXPECT_LT(rms, 1e-4);
  EXPECT_GT(std::sqrt(sq_off / model.size()), 5e-4);
}

TEST(RealData, MilkCartonBoxFromItsTwoSeenFaces) {
  HANDEY_SHARED_DATA_OR_SKIP(milk, "depth/pcl_milk/milk.pcd");
  const std::vector<Eigen::Vector3d> model = toDouble(readPcdPoints(milk));
  const BoxFit box = fitBox(model);
  ASSERT_TRUE(box.ok);
  std::printf("milk box: %d faces, explained %.3f, rms %.4f m, size %.4f x %.4f x %.4f m\n",
              box.faces, box.explained_fraction, box.rms, box.size.x(), box.size.y(), box.size.z());
  for (std::size_t f = 0; f < box.face_axis.size(); ++f) {
    const int ax = box.face_axis[f];
    int count = 0;
    for (const auto& p : model) {
      const Eigen::Vector3d l = box.pose.inverse() * p;
      count += std::abs(l[ax] - box.face_sign[f] * box.size[ax] / 2) < 0.005;
    }
    std::printf("  face on axis %d (sign %d): %d points\n", ax, box.face_sign[f], count);
  }
  // A carton: two seen side faces (their widths) and the top; the sides give the height.
  EXPECT_GE(box.faces, 2);
  EXPECT_GT(box.explained_fraction, 0.85);
  std::vector<double> sorted(box.size.data(), box.size.data() + 3);
  std::sort(sorted.begin(), sorted.end());
  EXPECT_GT(sorted[0], 0.06);
  EXPECT_LT(sorted[1], 0.11);
  EXPECT_NEAR(sorted[0], sorted[1], 0.01);  // a square base
  EXPECT_NEAR(sorted[2], 0.20, 0.02);
}

// The same carton, segmented model-free out of the whole scene, is a box-like object whose
// fitted box agrees with the model's box carried by the truth.
TEST(RealData, MilkCartonSegmentedInTheScene) {
  HANDEY_SHARED_DATA_OR_SKIP(milk, "depth/pcl_milk/milk.pcd");
  HANDEY_SHARED_DATA_OR_SKIP(scene_path, "depth/pcl_milk/milk_cartoon_all_small_clorox.pcd");
  const BoxFit box = fitBox(toDouble(readPcdPoints(milk)));
  ASSERT_TRUE(box.ok);
  const Pose truth = milkTruth() * box.pose;
  const DepthMap map = readPcd(scene_path);
  const SupportPlane plane = findSupportPlane(map);
  ASSERT_TRUE(plane.found);
  const Segmentation seg = segmentObjects(map, plane);
  const SegmentedObject* carton = nullptr;
  for (const auto& o : seg.objects) {
    if (!carton || (o.box.pose.translation() - truth.translation()).norm() <
                       (carton->box.pose.translation() - truth.translation()).norm()) {
      carton = &o;
    }
  }
  ASSERT_NE(carton, nullptr);
  const double centre_error = (carton->box.pose.translation() - truth.translation()).norm();
  std::printf("scene: %zu objects; carton %zu px, box %.4f %.4f %.4f, centre off by %.4f m\n",
              seg.objects.size(), carton->pixels.size(), carton->box.size.x(), carton->box.size.y(),
              carton->box.size.z(), centre_error);
  // Not asserted box-like: the carton's rounded edges and top leave 9 % of its points off
  // its three planes, beyond the default box_min_explained (0.925).
  std::printf("carton explained by its box: %.3f\n", carton->box.explained_fraction);
  EXPECT_GT(carton->box.explained_fraction, 0.85);
  EXPECT_LT(centre_error, 0.015);
  std::vector<double> a(box.size.data(), box.size.data() + 3);
  std::vector<double> b(carton->box.size.data(), carton->box.size.data() + 3);
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[k], b[k], 0.015) << k;
}

// The box built from milk.pcd, located in the real scene capture, within
// 1 cm and 3 degrees of the truth (the box model is centred on the box, so the truth is the
// fitted box's pose carried into the scene by milkTruth()).
TEST(RealData, MilkCartonLocalized) {
  HANDEY_SHARED_DATA_OR_SKIP(milk, "depth/pcl_milk/milk.pcd");
  HANDEY_SHARED_DATA_OR_SKIP(scene_path, "depth/pcl_milk/milk_cartoon_all_small_clorox.pcd");
  const BoxFit box = fitBox(toDouble(readPcdPoints(milk)));
  ASSERT_TRUE(box.ok);
  const Pose truth = milkTruth() * box.pose;
  const Localizer loc(std::make_shared<const Polyhedron>(Polyhedron::box(box.size)));
  const DepthMap map = readPcd(scene_path);
  const LocateReport report = loc.locate(map, LocateOptions{});
  ASSERT_TRUE(report.found) << report.stage.reason << " (best score " << report.best_score_seen
                            << ")";
  const PoseError error = symmetricPoseError(truth, report.best.model_in_world, loc.symmetries());
  std::printf("milk carton located: score %.3f, error %.4f m, %.3f deg\n", report.best.score,
              error.translation, error.rotation * 180.0 / M_PI);
  EXPECT_LT(error.translation, 0.01);
  EXPECT_LT(error.rotation, 3.0 * M_PI / 180.0);
}

}  // namespace
}  // namespace handey
