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

#include "core/relations/relation_solver.hpp"
#include "core/robot/arm_model.hpp"
#include "core/robot/gripper.hpp"
#include "core/world/scene.hpp"

class vtkActor;
class vtkCellPicker;
class vtkObject;
class vtkProp;
class vtkTextActor;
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
  /// A face of a body: (body name, index in the body's Polyhedron::faces()).
  using FaceRef = std::pair<std::string, int>;

  /// A pose of a plan worth marking in the view (drawn as a triad, a pin and a caption).
  struct Marker {
    enum class Kind { Grasp, RegraspPlacement, Placement };
    Kind kind = Kind::Grasp;
    Pose pose = Pose::Identity();
    std::string label;
  };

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
  /// Moves one body's actors, its face overlays included (cheap: a transform). Unknown names
  /// are ignored.
  void setBodyPose(const std::string& name, const Pose& pose);
  /// The pose a body is drawn at, nothing for an unknown body.
  std::optional<Pose> bodyPose(const std::string& name) const;
  /// The polyhedron a body is drawn with (its faces are the ones picking names), or null.
  PolyhedronPtr bodyGeometry(const std::string& name) const;

  // --- picking faces ---
  /// The bodies whose faces pickFace() may name; empty (the default) means every body that
  /// is not clutter. Clutter is never picked: it is translucent and the planner ignores it.
  void setPickable(std::vector<std::string> bodies);
  bool isPickable(const std::string& body) const;
  /// The planar face of a pickable body under a display position (pixels, origin
  /// bottom-left). Clutter is looked through; anything else in front (the arm, another body)
  /// hides what is behind it.
  std::optional<PickHit> pickFace(double x, double y) const;

  // --- overlays: faces, ghosts, freedom arrows, plan markers (none is pickable) ---
  /// Draws a set of faces, slightly lifted off their bodies, filled in `color` with a bold
  /// outline, under a name ("hover", "pick_a", "conflict"...). Replaces that set; faces of
  /// unknown bodies or out of range are left out. The overlays follow setBodyPose().
  void setFaceOverlay(const std::string& key, const std::vector<FaceRef>& faces,
                      const Eigen::Vector3d& color, double opacity = 0.9);
  void clearFaceOverlay(const std::string& key);
  /// The faces an overlay shows (those that exist), in order; empty when there is none.
  std::vector<FaceRef> faceOverlay(const std::string& key) const;
  /// The overlay's actors, one per face shown.
  std::vector<vtkActor*> faceOverlayActors(const std::string& key) const;
  /// The face under the cursor ("hover" overlay); a no-op when it is already the one shown.
  void highlightFace(const std::string& body, int face);
  void clearHover();
  std::optional<FaceRef> hoveredFace() const;
  /// Faces of conflicting relations ("conflict" overlay, red).
  void setConflictFaces(const std::vector<FaceRef>& faces);

  /// A translucent copy of a body's geometry at a world pose, its edges drawn too, under a
  /// name ("goal": A's final place, "located": where perception found it). Ignored for an
  /// unknown body.
  void setGhost(const std::string& key, const std::string& body, const Pose& pose,
                const Eigen::Vector3d& color, double opacity = 0.35);
  void clearGhost(const std::string& key);
  /// The ghost's surface actor, or null.
  vtkActor* ghostActor(const std::string& key) const;
  /// A translucent copy of the arm's links and gripper at configuration `q` (the commanded
  /// arm while the drawn one is the arm a controller reports). Ignored without an arm or for
  /// a q of the wrong size.
  void setArmGhost(const Eigen::VectorXd& q, double gripper_opening,
                   const Eigen::Vector3d& color = Eigen::Vector3d(0.3, 0.8, 1.0),
                   double opacity = 0.25);
  void clearArmGhost();
  /// The arm ghost's actors (links, then gripper boxes); empty when none is shown.
  const std::vector<vtkSmartPointer<vtkActor>>& armGhostActors() const { return arm_ghost_; }

  /// Arrows for the degrees of freedom a solution leaves: a double arrow through `anchor`
  /// (world) along each free translation, a ring with an arrowhead about each free rotation
  /// axis. `frame` is the frame the axes are given in (B's pose: FreeDof axes and points are
  /// in B's frame); `length` sets the glyphs' size (m).
  void setFreedomArrows(const Pose& frame, const std::vector<FreeDof>& free_dof,
                        const Eigen::Vector3d& anchor, double length = 0.06);
  void clearFreedomArrows();
  /// One actor per free degree of freedom, in the order given.
  const std::vector<vtkActor*>& freedomArrowActors() const { return arrow_actors_; }

  /// Replaces the plan markers; `size` is the length of a marker's triad (m).
  void setMarkers(const std::vector<Marker>& markers, double size = 0.04);
  void clearMarkers();
  int markerCount() const { return static_cast<int>(markers_.size()); }
  /// The glyph (triad and pin) actor of marker i, or null.
  vtkActor* markerActor(int i) const;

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
  // Adds an overlay prop (unpickable, removed by clear() or by its owner).
  void addOverlayProp(vtkProp* prop, const std::string& name);
  void removeOverlayProp(vtkProp* prop);
  void rebuildFacePickList();

  struct FaceOverlay {
    std::vector<FaceRef> faces;
    std::vector<vtkSmartPointer<vtkActor>> actors;  // parallel to faces
  };
  struct Ghost {
    std::string body;
    vtkSmartPointer<vtkActor> surface;
    vtkSmartPointer<vtkActor> edges;
  };
  struct MarkerProps {
    vtkSmartPointer<vtkActor> glyph;
    vtkSmartPointer<vtkTextActor> caption;
  };
  std::map<std::string, FaceOverlay> face_overlays_;
  std::map<std::string, Ghost> ghosts_;
  std::vector<vtkSmartPointer<vtkActor>> arm_ghost_;  // arm_actors_, then gripper_actors_
  std::vector<vtkActor*> arrow_actors_;
  std::vector<vtkSmartPointer<vtkActor>> arrow_props_;
  std::vector<MarkerProps> markers_;
  std::vector<std::string> pickable_;  // empty: every body that is not clutter
  std::map<std::string, Pose> body_poses_;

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
  vtkSmartPointer<vtkCellPicker> face_picker_;  // pickFace(): a pick list without clutter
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
