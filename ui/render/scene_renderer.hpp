#pragma once
// Maps a core Scene, the arm at a configuration and the gripper to VTK actors in one
// vtkRenderer, which a widget or an off-screen window can show. Keeps, for every actor, what
// it stands for (body, arm link, gripper part, annotation) so picking can name a body's face.

#include <vtkNew.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/robot/arm_model.hpp"
#include "core/robot/gripper.hpp"
#include "core/world/scene.hpp"

class vtkActor;
class vtkCellPicker;
class vtkObject;
class vtkProp;
class vtkTexture;

namespace handey {

/// Home: front-side view of the table with everything in view; VArea: the same direction,
/// framing the V-area.
enum class StandardView { Home, Front, Back, Left, Right, Top, Iso, VArea };

/// "home", "front", "back", "left", "right", "top", "iso", "v-area"; nullopt otherwise.
std::optional<StandardView> standardViewFromString(const std::string& name);

/// What an actor of the view stands for.
struct PropInfo {
  enum class Kind { Body, BodyEdges, ArmLink, Gripper, Annotation };
  Kind kind = Kind::Annotation;
  std::string name;                    ///< body, link, gripper part or annotation name
  int index = -1;                      ///< link index in ArmModel::links(), or body index
  PolyhedronPtr geometry;              ///< the polyhedron drawn, in the actor's own frame
  BodyRole role = BodyRole::Obstacle;  ///< Kind::Body
};

/// The result of picking at a display position.
struct PickHit {
  PropInfo info;
  int face = -1;  ///< planar face index in info.geometry->faces(), -1 if unknown
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  ///< world
};

class SceneRenderer {
 public:
  SceneRenderer();
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  vtkRenderer* renderer() const { return renderer_; }

  /// Rebuilds every actor. `arm` may be null (a scene without robot); `q` must then be empty.
  /// A gripper opening below zero means fully open.
  void setScene(const Scene& scene, ArmModelPtr arm, const Eigen::VectorXd& q);
  void clear();

  /// Moves the arm and gripper actors (cheap: transforms only).
  void setArmConfiguration(const Eigen::VectorXd& q, double gripper_opening);
  /// Moves the body actors to the scene's current poses (e.g. a held part).
  void updateBodyPoses(const Scene& scene);

  /// Points the camera along a standard direction and fits the workcell in view.
  void setView(StandardView view);
  /// Keeps the view direction and fits the workcell in view.
  void fitView();
  /// Keeps the view direction and fits a world box (e.g. the V-area) in view.
  void focusOn(const Eigen::AlignedBox3d& box, double zoom = 1.0);
  /// The scene's V-area (empty box when the scene has none).
  const Eigen::AlignedBox3d& vArea() const { return v_area_; }
  /// World box around everything of the workcell (not the floor grid).
  Eigen::AlignedBox3d workcellBounds() const;

  const PropInfo* infoOf(vtkProp* prop) const;
  /// The surface actor of a body, or null.
  vtkActor* bodyActor(const std::string& name) const;
  const std::vector<vtkActor*>& armActors() const { return arm_actors_; }
  const std::vector<vtkActor*>& gripperActors() const { return gripper_actors_; }
  int bodyActorCount() const { return static_cast<int>(body_actors_.size()); }

  /// Picks the surface under a display position (pixels, origin bottom-left, as VTK). The
  /// renderer must be in a render window that has been rendered.
  std::optional<PickHit> pick(double x, double y) const;
  /// Display position (pixels, origin bottom-left) of a world point under the current camera.
  Eigen::Vector2d project(const Eigen::Vector3d& world) const;

 private:
  vtkActor* addSurface(const PolyhedronPtr& geometry, const Eigen::Vector3d& color,
                       const PropInfo& info, bool hatched);
  void addAnnotations(const Scene& scene);
  void addFloor();
  void findOverheadBodies();
  // Bodies above the working volume (the ceiling) turn translucent while the camera is
  // above their underside, so they never hide the table.
  void updateOverheadOpacity();
  static void onStartRender(vtkObject* caller, unsigned long event, void* self, void* data);

  struct Overhead {
    vtkActor* surface = nullptr;
    std::vector<vtkActor*> edges;
    double bottom_z = 0;
  };
  std::vector<Overhead> overhead_;
  unsigned long start_observer_ = 0;
  Eigen::AlignedBox3d v_area_;

  vtkSmartPointer<vtkRenderer> renderer_;
  vtkSmartPointer<vtkCellPicker> picker_;
  vtkSmartPointer<vtkTexture> hatch_;
  std::map<vtkProp*, PropInfo> info_;
  std::vector<vtkSmartPointer<vtkProp>> props_;  // everything added, for clear()
  std::map<std::string, vtkActor*> body_actors_;
  std::map<std::string, std::vector<vtkActor*>> body_edge_actors_;

  ArmModelPtr arm_;
  std::optional<Gripper> gripper_;
  std::vector<vtkActor*> arm_actors_;               // parallel to arm_geometry_
  std::vector<std::pair<int, Pose>> arm_geometry_;  // link index, origin in the link
  std::vector<vtkActor*> arm_edge_actors_;          // parallel to arm_actors_
  std::vector<vtkActor*> gripper_actors_;  // force sensor, cross-piece, finger -y, finger +y
  Eigen::AlignedBox3d bounds_;
  bool growing_bounds_ = false;  // the arm's pose extends bounds_ only while building
};

}  // namespace handey
