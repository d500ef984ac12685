#include "core/cell/workcell.hpp"

#include <mutex>
#include <utility>

#include "core/common/error.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {

struct Workcell::Lazy {
  std::once_flag padded_once, solid_once;
  std::optional<CollisionWorld> padded, solid;
  std::mutex parts_mutex;
  // Node-based maps: references handed out stay valid as entries are added.
  std::map<std::string, std::unique_ptr<const Localizer>> localizers;
  std::map<std::string, std::vector<Placement>> placements;
};

namespace {

CollisionWorldOptions paddedOptions() {
  CollisionWorldOptions o;
  o.box_margin = kGrossMargin;
  o.part_margin = kGrossMargin;
  return o;
}

const Body& partBody(const Scene& scene, const std::string& part) {
  const Body* body = scene.findBody(part);
  HANDEY_THROW_UNLESS(body != nullptr && body->role == BodyRole::Part && body->geometry,
                      scene.source, "part", "no part '" + part + "' with geometry in the scene");
  return *body;
}

}  // namespace

Workcell::Workcell(const Scene& scene)
    : scene_(scene),
      arm_(loadSceneArm(scene)),
      ik_(IkSolver::create(arm_)),
      gripper_(scene.gripper),
      collision_(arm_, gripper_, scene),
      lazy_(std::make_unique<Lazy>()) {}

Workcell::~Workcell() = default;

WorkcellPtr Workcell::build(const Scene& scene) { return WorkcellPtr(new Workcell(scene)); }

const CollisionWorld& Workcell::padded() const {
  std::call_once(lazy_->padded_once,
                 [&] { lazy_->padded.emplace(collision_, scene_, paddedOptions()); });
  return *lazy_->padded;
}

const CollisionWorld& Workcell::solid() const {
  std::call_once(lazy_->solid_once,
                 [&] { lazy_->solid.emplace(collision_, withClutterAsObstacles(scene_)); });
  return *lazy_->solid;
}

const Localizer& Workcell::localizer(const std::string& part) const {
  const Body& body = partBody(scene_, part);
  const std::lock_guard<std::mutex> lock(lazy_->parts_mutex);
  auto& slot = lazy_->localizers[part];
  if (!slot) slot = std::make_unique<const Localizer>(body.geometry);
  return *slot;
}

const std::vector<Placement>& Workcell::placements(const std::string& part) const {
  const Body& body = partBody(scene_, part);
  const std::lock_guard<std::mutex> lock(lazy_->parts_mutex);
  const auto found = lazy_->placements.find(part);
  if (found != lazy_->placements.end()) return found->second;
  return lazy_->placements.emplace(part, computePlacements(*body.geometry, part)).first->second;
}

CellState Workcell::initialState() const {
  CellState state;
  state.q = sceneConfiguration(scene_, *arm_);
  state.opening = scene_.state.gripper_opening;
  if (scene_.held()) state.held = HeldPart{*scene_.held(), scene_.heldInTool()};
  return state;
}

CollisionWorld Workcell::in(const CellState& state, const CollisionWorld& world) const {
  CollisionWorld copy = world;
  for (const auto& [name, pose] : state.moved) {
    // The clutter is in the solid world only: the others do not model it.
    if (copy.hasBody(name)) copy.setBodyPose(name, pose);
  }
  if (state.sensed) copy.setSensed(*state.sensed);
  return copy;
}

Scene Workcell::sceneIn(const CellState& state) const {
  Scene scene = scene_;
  for (const auto& [name, pose] : state.moved) {
    if (scene.held() && *scene.held() == name) continue;  // it follows the tool
    scene.setPose(name, pose);
  }
  if (state.sensed) scene.sensed = *state.sensed;
  scene.state.q.assign(state.q.data(), state.q.data() + state.q.size());
  scene.state.gripper_opening = state.opening;
  return scene;
}

bool Workcell::fits(const Scene& world) const {
  const RobotSpec& a = scene_.robot;
  const RobotSpec& b = world.robot;
  if (a.urdf_resolved != b.urdf_resolved || a.packages != b.packages ||
      a.base_pose.matrix() != b.base_pose.matrix() || a.tool_link != b.tool_link ||
      a.srdf_resolved != b.srdf_resolved) {
    return false;
  }
  const GripperSpec& g = scene_.gripper;
  const GripperSpec& h = world.gripper;
  if (g.mount_pose.matrix() != h.mount_pose.matrix() || g.opening_min != h.opening_min ||
      g.opening_max != h.opening_max || g.finger != h.finger || g.cross_piece != h.cross_piece ||
      g.force_sensor != h.force_sensor || g.grip_depth != h.grip_depth) {
    return false;
  }
  if (world.bodies().size() != scene_.bodies().size()) return false;
  for (const Body& body : world.bodies()) {
    const Body* mine = scene_.findBody(body.name);
    if (mine == nullptr || mine->role != body.role || mine->geometry != body.geometry) return false;
  }
  return true;
}

WorkcellPtr Workcell::forScene(const Scene& world, const WorkcellPtr& hint) {
  if (hint && hint->fits(world)) return hint;
  return build(world);
}

CellState Workcell::stateOf(const Scene& world) const {
  CellState state;
  for (const Body& body : world.bodies()) {
    const Body* mine = scene_.findBody(body.name);
    HANDEY_THROW_UNLESS(mine != nullptr, world.source, "bodies." + body.name,
                        "a body the workcell model was not built with");
    if (mine->pose.matrix() != body.pose.matrix()) state.moved[body.name] = body.pose;
  }
  if (world.sensed.boxes != scene_.sensed.boxes) state.sensed = world.sensed;
  if (!world.state.q.empty()) {
    state.q = Eigen::Map<const Eigen::VectorXd>(world.state.q.data(),
                                                static_cast<Eigen::Index>(world.state.q.size()));
  }
  state.opening = world.state.gripper_opening;
  if (world.held()) state.held = HeldPart{*world.held(), world.heldInTool()};
  return state;
}

}  // namespace handey
