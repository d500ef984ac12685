#include "ui/controllers/perception_controller.hpp"

#include <gtest/gtest.h>

#include <QSignalSpy>
#include <cmath>

#include "core/perception/depth_io.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

class PerceptionControllerTest : public ::testing::Test {
 protected:
  void SetUp() override { scene_ = loadScene(test::modelPath("scenes/figure1.scene.json")); }
  Scene scene_;
};

TEST_F(PerceptionControllerTest, AnAcquiredMapIsShownInFalseColourWithItsRange) {
  PerceptionController c;
  QSignalSpy changed(&c, &PerceptionController::mapChanged);
  ASSERT_TRUE(c.acquire(scene_, 3));
  EXPECT_EQ(changed.count(), 1);
  ASSERT_TRUE(c.hasMap());
  // The table is about 1.1 m below the sensor; the range covers it and the parts above it.
  EXPECT_GT(c.minDepth(), 0.4);
  EXPECT_LT(c.maxDepth(), 2.0);
  EXPECT_LT(c.minDepth(), c.maxDepth());
  const QImage image = c.falseColour();
  ASSERT_EQ(image.width(), 640);
  ASSERT_EQ(image.height(), 480);
  // A pixel's colour is the colour of its depth; a pixel without return is black.
  int checked = 0;
  for (int v = 0; v < 480; v += 37) {
    for (int u = 0; u < 640; u += 41) {
      const std::optional<double> d = c.depthAt(u, v);
      const QRgb px = image.pixel(u, v);
      if (!d) {
        EXPECT_EQ(px, qRgb(0, 0, 0));
        continue;
      }
      ++checked;
      const double t = (*d - c.minDepth()) / (c.maxDepth() - c.minDepth());
      EXPECT_EQ(px, PerceptionController::colourAt(t).rgb()) << u << "," << v;
      EXPECT_NEAR(*d, c.map().at(u, v), 1e-6);
    }
  }
  EXPECT_GT(checked, 100);
  EXPECT_FALSE(c.depthAt(-1, 0).has_value());
  EXPECT_FALSE(c.depthAt(640, 0).has_value());
  // Near is warm (red), far is cold (blue); the bar runs from near at the top.
  EXPECT_GT(PerceptionController::colourAt(0.0).red(), PerceptionController::colourAt(0.0).blue());
  EXPECT_GT(PerceptionController::colourAt(1.0).blue(), PerceptionController::colourAt(1.0).red());
  const QImage bar = c.colourBar(10, 100);
  EXPECT_EQ(bar.pixel(5, 0), PerceptionController::colourAt(0.0).rgb());
  EXPECT_EQ(bar.pixel(5, 99), PerceptionController::colourAt(1.0).rgb());
}

TEST_F(PerceptionControllerTest, LocatingShowsTheMatchedModelEdgesAtTheFoundPose) {
  PerceptionController c;
  ASSERT_TRUE(c.acquire(scene_, 1));
  QSignalSpy finished(&c, &PerceptionController::locateFinished);
  ASSERT_TRUE(c.locate(scene_, "A"));
  ASSERT_EQ(finished.count(), 1);
  EXPECT_TRUE(finished.at(0).at(0).toBool());
  ASSERT_TRUE(c.isLocated());
  EXPECT_GT(c.score(), 0.5);
  EXPECT_LT((c.locatedPose().translation() - scene_.body("A").pose.translation()).norm(), 0.005);
  ASSERT_FALSE(c.segments().empty());
  ASSERT_FALSE(c.modelEdges().empty());
  int matched_edges = 0, matched_segments = 0;
  for (const auto& e : c.modelEdges()) matched_edges += e.matched ? 1 : 0;
  for (const auto& s : c.segments()) matched_segments += s.matched ? 1 : 0;
  EXPECT_GE(matched_edges, 2);
  EXPECT_GE(matched_segments, 2);
  EXPECT_LT(matched_edges, static_cast<int>(c.modelEdges().size()));  // hidden edges too
  // Projected edges land inside the image near A.
  for (const auto& e : c.modelEdges()) {
    EXPECT_GT(e.a.x(), 0.0);
    EXPECT_LT(e.a.x(), 640.0);
  }
}

TEST_F(PerceptionControllerTest, AMapWithoutThePartSaysWhyAndBadInputIsASignal) {
  Scene empty = scene_;
  empty.removeBody("A");
  PerceptionController c;
  QSignalSpy errors(&c, &PerceptionController::errorOccurred);
  EXPECT_FALSE(c.locate(scene_, "A"));  // no map yet
  EXPECT_EQ(errors.count(), 1);
  ASSERT_TRUE(c.acquire(empty, 1));
  EXPECT_FALSE(c.locate(scene_, "A"));
  EXPECT_FALSE(c.isLocated());
  EXPECT_FALSE(c.notFoundReason().isEmpty());
  EXPECT_TRUE(c.modelEdges().empty());
  EXPECT_FALSE(c.locate(scene_, "table"));  // not a part
  EXPECT_EQ(errors.count(), 2);
  EXPECT_FALSE(c.loadDepth("/nonexistent/d.png", "/nonexistent/d.json"));
  ASSERT_EQ(errors.count(), 3);
  EXPECT_TRUE(errors.at(2).at(0).toString().contains("/nonexistent/"));
  EXPECT_TRUE(c.hasMap());  // the previous map stays
}

// Part B upside down in the V-area: its groove and closed end face the table, so the map
// cannot tell it from its half turn; the controller says which turn before the range finder
// would. Part A in Figure 1 leaves nothing to advise.
TEST_F(PerceptionControllerTest, PosesTheMapCannotTellApartComeWithTheTurnThatWould) {
  Scene scene = scene_;
  for (const char* c : {"clutter_1", "clutter_2", "clutter_3", "A"}) scene.removeBody(c);
  Body part;
  part.name = "P";
  part.role = BodyRole::Part;
  part.shape.kind = Shape::Kind::Mesh;
  part.shape.mesh = test::modelPath("parts/part_b.stl");
  // Rx(pi): the top with the groove down; B's top is 7.2 mm above its frame's origin.
  part.pose = poseFromXyzRpy(Eigen::Vector3d(0.49, 0.06, 0.0072), Eigen::Vector3d(M_PI, 0, 0.4));
  scene.addBody(part);
  PerceptionController c;
  ASSERT_TRUE(c.acquire(scene, 3));
  ASSERT_TRUE(c.locate(scene, "P"));
  ASSERT_EQ(c.alternatives().size(), 1u);
  EXPECT_TRUE(c.secondLookAdvice().contains("2 distinct poses"))
      << c.secondLookAdvice().toStdString();
  EXPECT_TRUE(c.secondLookAdvice().contains("turn")) << c.secondLookAdvice().toStdString();

  ASSERT_TRUE(c.acquire(scene_, 3));
  ASSERT_TRUE(c.locate(scene_, "A"));
  EXPECT_TRUE(c.alternatives().empty());
  EXPECT_TRUE(c.secondLookAdvice().isEmpty());
}

TEST_F(PerceptionControllerTest, AMapFromFilesLoads) {
  PerceptionController sim;
  ASSERT_TRUE(sim.acquire(scene_, 2));
  const std::string dir = test::tempDir();
  writeDepthPng(sim.map(), dir + "/d.png", dir + "/d.json");
  PerceptionController c;
  ASSERT_TRUE(
      c.loadDepth(QString::fromStdString(dir + "/d.png"), QString::fromStdString(dir + "/d.json")));
  EXPECT_NEAR(c.minDepth(), sim.minDepth(), 0.001);
  EXPECT_TRUE(c.locate(scene_, "A"));
}

// The locate uses the map's own noise, and a map whose table is out of place (a 2 % depth-scale
// error) comes with the calibration warning the window shows before the answer.
TEST_F(PerceptionControllerTest, TheMapsNoiseIsUsedAndAMiscalibratedMapIsNamed) {
  PerceptionController c;
  ASSERT_TRUE(c.acquire(scene_, 2));
  c.locate(scene_, "A");
  EXPECT_NEAR(c.noiseUsed(), 0.0005, 0.0002);
  EXPECT_TRUE(c.calibrationWarning().isEmpty()) << c.calibrationWarning().toStdString();

  RangeSimOptions sim;
  sim.scale_error = 0.02;
  const DepthMap far = renderDepth(scene_, CameraModel::fromRangeFinder(scene_.range_finder), sim);
  const std::string dir = test::tempDir();
  writeDepthPng(far, dir + "/far.png", dir + "/far.json");
  ASSERT_TRUE(c.loadDepth(QString::fromStdString(dir + "/far.png"),
                          QString::fromStdString(dir + "/far.json")));
  c.locate(scene_, "A");
  EXPECT_TRUE(c.calibrationWarning().contains("mm below")) << c.calibrationWarning().toStdString();
}

}  // namespace
}  // namespace handey
