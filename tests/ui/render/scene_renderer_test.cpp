// SceneRenderer: one actor per body, per arm link geometry and per gripper box; an
// off-screen render of the Figure-1 workcell that actually draws them; picking names the
// body and face under a pixel. Rendering needs an X display (the suite runs under xvfb-run);
// those tests skip without one.

#include "ui/render/scene_renderer.hpp"

#include <gtest/gtest.h>
#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkPropCollection.h>
#include <vtkProperty.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <set>

#include "tests/support/test_support.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/render/offscreen_render.hpp"

#define HANDEY_DISPLAY_OR_SKIP()                                                  \
  if (!std::getenv("DISPLAY") || !*std::getenv("DISPLAY")) {                      \
    GTEST_SKIP() << "no X display (DISPLAY unset): run under xvfb-run to render"; \
  }

namespace handey {
namespace {

constexpr int kWidth = 640;
constexpr int kHeight = 480;

class SceneRendererTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(
        workcell_.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
    renderer_.setScene(workcell_.scene(), workcell_.arm(), workcell_.configuration());
    renderer_.setView(StandardView::Home);
  }

  // World centre of a body's bounding box.
  Eigen::Vector3d centreOf(const std::string& name) const {
    const Body& body = workcell_.scene().body(name);
    return body.pose * body.geometry->bounds().center();
  }

  static Eigen::Vector3i pixel(vtkImageData* image, const Eigen::Vector2d& at) {
    const int x = std::clamp(static_cast<int>(std::lround(at.x())), 0, kWidth - 1);
    const int y = std::clamp(static_cast<int>(std::lround(at.y())), 0, kHeight - 1);
    const auto* p = static_cast<const unsigned char*>(image->GetScalarPointer(x, y, 0));
    return {p[0], p[1], p[2]};
  }

  WorkcellController workcell_;
  SceneRenderer renderer_;
};

TEST_F(SceneRendererTest, BuildsAnActorPerBodyArmLinkGeometryAndGripperBox) {
  const Scene& scene = workcell_.scene();
  EXPECT_EQ(renderer_.bodyActorCount(), static_cast<int>(scene.bodies().size()));
  for (const Body& body : scene.bodies()) {
    vtkActor* actor = renderer_.bodyActor(body.name);
    ASSERT_NE(actor, nullptr) << body.name;
    const PropInfo* info = renderer_.infoOf(actor);
    ASSERT_NE(info, nullptr);
    EXPECT_EQ(info->kind, PropInfo::Kind::Body);
    EXPECT_EQ(info->name, body.name);
    // Clutter is drawn differently from what the planner knows: translucent and hatched.
    const bool clutter = body.role == BodyRole::Clutter;
    EXPECT_EQ(actor->GetTexture() != nullptr, clutter) << body.name;
    EXPECT_EQ(actor->GetProperty()->GetOpacity() < 1.0, clutter) << body.name;
  }
  std::size_t visuals = 0;
  for (const Link& link : workcell_.arm()->links()) visuals += link.visual.size();
  EXPECT_GT(visuals, 0u);
  EXPECT_EQ(renderer_.armActors().size(), visuals);
  EXPECT_EQ(renderer_.gripperActors().size(), 4u);  // force sensor, cross-piece, 2 fingers
}

TEST_F(SceneRendererTest, GripperSitsOnTheToolLink) {
  const Pose tool = workcell_.arm()->toolPose(workcell_.configuration());
  const Pose frame = tool * workcell_.scene().gripper.mount_pose;
  vtkMatrix4x4* m = renderer_.gripperActors()[0]->GetUserMatrix();
  ASSERT_NE(m, nullptr);
  const Eigen::Vector3d centre(m->GetElement(0, 3), m->GetElement(1, 3), m->GetElement(2, 3));
  const double half = 0.5 * workcell_.scene().gripper.force_sensor.z();
  EXPECT_NEAR((centre - frame * Eigen::Vector3d(0, 0, half)).norm(), 0.0, 1e-9);
}

// The arm a jog commands, drawn faint beside the one a controller reports: the same link and
// gripper geometry, translucent, at its own configuration; gone once cleared or rebuilt.
TEST_F(SceneRendererTest, TheArmGhostIsTheArmsGeometryTranslucentAtItsOwnConfiguration) {
  Eigen::VectorXd q = workcell_.configuration();
  q[0] += 0.4;
  renderer_.setArmGhost(q, 0.02);
  const auto& ghost = renderer_.armGhostActors();
  ASSERT_EQ(ghost.size(), renderer_.armActors().size() + renderer_.gripperActors().size());
  for (std::size_t i = 0; i < ghost.size(); ++i) {
    EXPECT_LT(ghost[i]->GetProperty()->GetOpacity(), 0.5);
    EXPECT_EQ(ghost[i]->GetPickable(), 0);
  }
  // The gripper's force sensor of the ghost sits on the ghost's tool.
  const Pose frame = workcell_.arm()->toolPose(q) * workcell_.scene().gripper.mount_pose;
  vtkMatrix4x4* m = ghost[renderer_.armActors().size()]->GetUserMatrix();
  ASSERT_NE(m, nullptr);
  const Eigen::Vector3d centre(m->GetElement(0, 3), m->GetElement(1, 3), m->GetElement(2, 3));
  const double half = 0.5 * workcell_.scene().gripper.force_sensor.z();
  EXPECT_NEAR((centre - frame * Eigen::Vector3d(0, 0, half)).norm(), 0.0, 1e-9);
  renderer_.setArmGhost(Eigen::VectorXd::Zero(2), 0.02);  // the wrong size: ignored
  EXPECT_EQ(renderer_.armGhostActors().size(), ghost.size());
  renderer_.clearArmGhost();
  EXPECT_TRUE(renderer_.armGhostActors().empty());
  renderer_.setArmGhost(q, 0.02);
  renderer_.setScene(workcell_.scene(), workcell_.arm(), workcell_.configuration());
  EXPECT_TRUE(renderer_.armGhostActors().empty());
}

TEST_F(SceneRendererTest, WholeWorkcellIsInsideTheHomeView) {
  HANDEY_DISPLAY_OR_SKIP();
  OffscreenRender view(renderer_, kWidth, kHeight);
  renderer_.setView(StandardView::Home);  // fits the window's aspect ratio
  view.render();
  const Eigen::AlignedBox3d box = renderer_.workcellBounds();
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector2d p =
        renderer_.project(box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i)));
    EXPECT_GE(p.x(), -1.0);
    EXPECT_LE(p.x(), kWidth + 1.0);
    EXPECT_GE(p.y(), -1.0);
    EXPECT_LE(p.y(), kHeight + 1.0);
  }
}

TEST_F(SceneRendererTest, OffscreenImageShowsPartAAndTheTableOverTheBackground) {
  HANDEY_DISPLAY_OR_SKIP();
  OffscreenRender view(renderer_, kWidth, kHeight);
  vtkSmartPointer<vtkImageData> image = view.render();
  int dims[3];
  image->GetDimensions(dims);
  ASSERT_EQ(dims[0], kWidth);
  ASSERT_EQ(dims[1], kHeight);
  const Eigen::Vector2d at_a = renderer_.project(centreOf("A"));
  const Eigen::Vector2d at_table = renderer_.project(centreOf("table"));

  // The same camera with nothing drawn: the background alone.
  vtkPropCollection* props = renderer_.renderer()->GetViewProps();
  props->InitTraversal();
  while (vtkProp* prop = props->GetNextProp()) prop->VisibilityOff();
  vtkSmartPointer<vtkImageData> background = view.render();

  for (const auto& [name, at] : {std::pair{"A", at_a}, std::pair{"table", at_table}}) {
    const Eigen::Vector3i drawn = pixel(image, at);
    const Eigen::Vector3i empty = pixel(background, at);
    EXPECT_GT((drawn - empty).cwiseAbs().sum(), 30)
        << name << " at pixel (" << at.transpose() << "): drawn " << drawn.transpose()
        << " vs background " << empty.transpose();
  }
  // Shaded faces, edges and labels: far more colours than a gradient row.
  std::set<int> colours;
  for (int y = 0; y < kHeight; y += 2) {
    for (int x = 0; x < kWidth; x += 2) {
      const Eigen::Vector3i c = pixel(image, Eigen::Vector2d(x, y));
      colours.insert((c[0] << 16) | (c[1] << 8) | c[2]);
    }
  }
  EXPECT_GT(colours.size(), 500u);
}

TEST_F(SceneRendererTest, PickingAtThePartsProjectedFaceCentroidNamesPartAAndTheFace) {
  HANDEY_DISPLAY_OR_SKIP();
  OffscreenRender view(renderer_, kWidth, kHeight);
  view.render();
  const Body& a = workcell_.scene().body("A");
  const Eigen::Vector3d to_camera =
      Eigen::Map<const Eigen::Vector3d>(renderer_.renderer()->GetActiveCamera()->GetPosition());
  // The face of A that looks most towards the camera, picked at its projected centroid.
  int best = -1;
  double best_dot = 0;
  for (const Face& face : a.geometry->faces()) {
    const Eigen::Vector3d centroid = a.pose * face.centroid;
    const double d = (a.pose.linear() * face.normal).dot((to_camera - centroid).normalized());
    if (d > best_dot) {
      best_dot = d;
      best = face.index;
    }
  }
  ASSERT_GE(best, 0);
  const Eigen::Vector2d at = renderer_.project(a.pose * a.geometry->faces()[best].centroid);
  const std::optional<PickHit> hit = renderer_.pick(at.x(), at.y());
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->info.kind, PropInfo::Kind::Body);
  EXPECT_EQ(hit->info.name, "A");
  EXPECT_EQ(hit->face, best);
}

// pickFace() serves hover and click: clutter (translucent, unknown to the planner) is looked
// through, a solid body in front hides the face, and only pickable bodies are named.
TEST_F(SceneRendererTest, PickFaceLooksThroughClutterAndThroughEverythingButTheChosenParts) {
  HANDEY_DISPLAY_OR_SKIP();
  const Body& a = workcell_.scene().body("A");
  const Eigen::Vector3d eye =
      Eigen::Map<const Eigen::Vector3d>(renderer_.renderer()->GetActiveCamera()->GetPosition());
  const Face& top = *std::max_element(
      a.geometry->faces().begin(), a.geometry->faces().end(), [&](const Face& x, const Face& y) {
        const auto facing = [&](const Face& f) {
          return (a.pose.linear() * f.normal).dot((eye - a.pose * f.centroid).normalized());
        };
        return facing(x) < facing(y);
      });
  const Eigen::Vector3d centroid = a.pose * top.centroid;
  // A small box on the line of sight, 6 cm in front of the face.
  Pose veil_pose = Pose::Identity();
  veil_pose.translation() = centroid + (eye - centroid).normalized() * 0.06;
  for (const BodyRole role : {BodyRole::Clutter, BodyRole::Obstacle}) {
    Scene scene = workcell_.scene();
    test::addBox(scene, "veil", role, Eigen::Vector3d::Constant(0.02), veil_pose);
    SceneRenderer renderer;
    renderer.setScene(scene, workcell_.arm(), workcell_.configuration());
    OffscreenRender view(renderer, kWidth, kHeight);
    renderer.setView(StandardView::Home);
    view.render();
    const Eigen::Vector2d at = renderer.project(centroid);
    const std::optional<PickHit> any = renderer.pick(at.x(), at.y());
    ASSERT_TRUE(any.has_value());
    EXPECT_EQ(any->info.name, "veil");  // the plain pick sees the box first
    const std::optional<PickHit> face = renderer.pickFace(at.x(), at.y());
    if (role == BodyRole::Clutter) {
      ASSERT_TRUE(face.has_value());
      EXPECT_EQ(face->info.name, "A");
      EXPECT_EQ(face->face, top.index);
    } else {
      ASSERT_TRUE(face.has_value());
      EXPECT_EQ(face->info.name, "veil");  // an obstacle is solid and pickable
      // Once the relation's parts are chosen, only their faces are picked, through anything
      // else: a face resting on the table or behind the arm can still be pointed at.
      renderer.setPickable({"A", "B"});
      const std::optional<PickHit> through = renderer.pickFace(at.x(), at.y());
      ASSERT_TRUE(through.has_value());
      EXPECT_EQ(through->info.name, "A");
      EXPECT_EQ(through->face, top.index);
    }
  }
}

// Overlays never change the workcell: the face overlay, the ghost, the arrows and the markers
// are unpickable extra actors, and clear() (a new scene) removes them all.
TEST_F(SceneRendererTest, OverlaysAreExtraUnpickableActorsThatANewSceneRemoves) {
  const int before = renderer_.renderer()->GetViewProps()->GetNumberOfItems();
  renderer_.setFaceOverlay("picks", {{"A", 0}, {"B", 1}, {"nobody", 0}, {"A", 999}},
                           Eigen::Vector3d(0, 1, 1));
  EXPECT_EQ(renderer_.faceOverlay("picks"),
            (std::vector<SceneRenderer::FaceRef>{{"A", 0}, {"B", 1}}));
  renderer_.setGhost("goal", "A", test::translation(0, 0, 0.1), Eigen::Vector3d(0, 1, 0));
  renderer_.setGhost("none", "nobody", Pose::Identity(), Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(renderer_.ghostActor("none"), nullptr);
  FreeDof slide;
  slide.axis = Eigen::Vector3d::UnitX();
  FreeDof turn;
  turn.kind = FreeDof::Kind::Rotation;
  turn.axis = Eigen::Vector3d::UnitZ();
  renderer_.setFreedomArrows(Pose::Identity(), {slide, turn}, Eigen::Vector3d(0, 0, 0.5));
  renderer_.setMarkers({{SceneRenderer::Marker::Kind::Grasp, Pose::Identity(), "grasp A"}});
  // 2 faces + ghost surface and edges + 2 arrows + marker glyph and caption.
  EXPECT_EQ(renderer_.renderer()->GetViewProps()->GetNumberOfItems(), before + 8);
  EXPECT_FALSE(renderer_.ghostActor("goal")->GetPickable());
  EXPECT_EQ(renderer_.freedomArrowActors().size(), 2u);
  // Replacing a set replaces it; clearing one leaves the others.
  renderer_.setFaceOverlay("picks", {{"A", 2}}, Eigen::Vector3d(0, 1, 1));
  EXPECT_EQ(renderer_.renderer()->GetViewProps()->GetNumberOfItems(), before + 7);
  renderer_.clearGhost("goal");
  EXPECT_EQ(renderer_.renderer()->GetViewProps()->GetNumberOfItems(), before + 5);
  renderer_.setScene(workcell_.scene(), workcell_.arm(), workcell_.configuration());
  EXPECT_EQ(renderer_.renderer()->GetViewProps()->GetNumberOfItems(), before);
  EXPECT_TRUE(renderer_.faceOverlay("picks").empty());
  EXPECT_TRUE(renderer_.freedomArrowActors().empty());
  EXPECT_EQ(renderer_.markerCount(), 0);
}

}  // namespace
}  // namespace handey
