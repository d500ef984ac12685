// The collision world built and a handle's state kept: the shapes of the links, the gripper and
// the bodies, the pair tables with the pairs never checked and why, the handle's moved bodies
// and sensed occupancy (copy on write, so copies share the model), and what a handle tells of
// its model.

#include "core/collision/collision_world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/collision/collision_world_internal.hpp"
#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {

using detail::boxGeom;
using detail::finishObject;
using detail::Geom;
using detail::makeGeomGrid;
using detail::Object;
using detail::PartModel;
using detail::polyGeom;
using detail::StaticBody;

// The state half of a world: the bodies that moved (or the sensed occupancy that was
// replaced) since the model was built, one entry per static body, null where unchanged. Shared
// between copies of a handle until one of them changes it (copy on write).
struct CollisionWorld::Bodies {
  std::vector<std::shared_ptr<const StaticBody>> changed;
};

const StaticBody& CollisionWorld::Impl::bodyAt(const CollisionWorld::Bodies* bodies, int s) const {
  if (bodies != nullptr && bodies->changed[static_cast<size_t>(s)]) {
    return *bodies->changed[static_cast<size_t>(s)];
  }
  return statics[static_cast<size_t>(s)];
}

void CollisionWorld::Impl::build(const Scene& scene, const Impl* like) {
  HANDEY_REQUIRE(arm != nullptr, "no arm model given");
  const auto& links = arm->links();
  link_count = static_cast<int>(links.size());
  // The trees and hulls of a detailed arm's links are most of a world's construction: a world
  // of another scene for the same arm takes them from one already built.
  const bool reuse = like != nullptr && like->arm == arm &&
                     like->options.link_convex_hulls == options.link_convex_hulls &&
                     like->options.hull_pretest == options.hull_pretest;
  for (const Link& link : links) {
    Object object;
    object.name = link.name;
    if (reuse) {
      object = like->objects[objects.size()];
      objects.push_back(std::move(object));
      continue;
    }
    for (const LinkGeometry& lg : link.collision) {
      if (!lg.shape || lg.shape->triangles().empty()) continue;
      object.geoms.push_back(
          polyGeom(lg.shape, lg.origin, options.link_convex_hulls, options.hull_pretest));
    }
    finishObject(object);
    objects.push_back(std::move(object));
  }
  gripper_first = static_cast<int>(objects.size());
  for (int i = 0; i < 4; ++i) {
    Object object;
    object.name = Gripper::kBoxNames[static_cast<size_t>(i)];
    // Without a gripper the boxes stay as empty objects, so indices keep their meaning and
    // every pair with them is skipped.
    if (options.with_gripper) {
      object.geoms.push_back(boxGeom(gripper.boxSize(i), Pose::Identity()));
    }
    finishObject(object);
    objects.push_back(std::move(object));
  }
  buildStatics(scene);
  buildPairs();
  buildLeverArms();
}

void CollisionWorld::Impl::buildStatics(const Scene& scene) {
  for (const Body& body : scene.bodies()) {
    if (body.role == BodyRole::Clutter) continue;  // the planner does not know it exists
    StaticBody s;
    s.object.name = body.name;
    s.pose = body.pose;
    s.part = body.role == BodyRole::Part;
    HANDEY_THROW_UNLESS(isFinite(body.pose), scene.source, "bodies." + body.name + ".pose",
                        "pose is not finite");
    if (body.shape.kind == Shape::Kind::Box) {
      HANDEY_THROW_UNLESS((body.shape.box.array() > 0.0).all() && body.shape.box.allFinite(),
                          scene.source, "bodies." + body.name + ".shape.box",
                          "box size must be positive");
      s.object.geoms.push_back(boxGeom(
          body.shape.box + Eigen::Vector3d::Constant(2.0 * std::max(0.0, options.box_margin)),
          Pose::Identity()));
    } else {
      HANDEY_THROW_UNLESS(body.geometry && !body.geometry->triangles().empty(), scene.source,
                          "bodies." + body.name + ".shape",
                          "body '" + body.name + "' has no geometry");
      s.object.geoms.push_back(
          polyGeom(body.geometry, Pose::Identity(), false, options.hull_pretest));
    }
    finishObject(s.object);
    for (const Geom& g : s.object.geoms) s.world_obbs.push_back(transformObb(s.pose, g.obb));
    s.world_center = s.pose * s.object.sphere_center;
    statics.push_back(std::move(s));
    if (body.role == BodyRole::Part) {
      PartModel part;
      part.object = statics.back().object;
      part.static_index = static_cast<int>(statics.size()) - 1;
      parts.push_back(std::move(part));
      // Lying in the world, with a margin (the held part, copied above, stays exact).
      if (options.part_margin > 0.0 && body.geometry && !body.geometry->vertices().empty()) {
        Eigen::AlignedBox3d bounds;
        for (const Eigen::Vector3d& v : body.geometry->vertices()) bounds.extend(v);
        Pose centre = Pose::Identity();
        centre.translation() = bounds.center();
        StaticBody& lying = statics.back();
        lying.object.geoms.push_back(
            boxGeom(bounds.sizes() + Eigen::Vector3d::Constant(2.0 * options.part_margin), centre));
        finishObject(lying.object);
        lying.world_obbs.clear();
        for (const Geom& g : lying.object.geoms)
          lying.world_obbs.push_back(transformObb(lying.pose, g.obb));
        lying.world_center = lying.pose * lying.object.sphere_center;
      }
    }
  }
  // What the sensor saw, always present (perhaps empty) so that pair tables keep their size
  // when it is replaced.
  sensed_static = static_cast<int>(statics.size());
  statics.push_back(sensedStatic(scene.sensed, scene.source));
}

StaticBody CollisionWorld::Impl::sensedStatic(const SensedOccupancy& sensed,
                                              const std::string& source) {
  StaticBody s;
  s.object.name = kSensedBodyName;
  for (size_t k = 0; k < sensed.boxes.size(); ++k) {
    const Eigen::Matrix<double, 6, 1>& b = sensed.boxes[k];
    const Eigen::Vector3d lo = b.head<3>(), hi = b.tail<3>();
    HANDEY_THROW_UNLESS(b.allFinite() && (hi.array() > lo.array()).all(), source,
                        "sensed.boxes[" + std::to_string(k) + "]",
                        "a sensed box must be finite with max above min");
    Pose local = Pose::Identity();
    local.translation() = 0.5 * (lo + hi);
    s.object.geoms.push_back(boxGeom(hi - lo, local));
  }
  finishObject(s.object);
  for (const Geom& g : s.object.geoms) s.world_obbs.push_back(transformObb(s.pose, g.obb));
  s.world_center = s.object.sphere_center;
  s.grid = makeGeomGrid(s.world_obbs);
  return s;
}

void CollisionWorld::Impl::buildPairs() {
  const int n_objects = static_cast<int>(objects.size());
  const int n_statics = static_cast<int>(statics.size());
  const int dof = arm->dof();
  const int tool = toolLinkObject();

  // Link pairs named by the model (adjacent links and SRDF pairs); any URDF link merged into
  // one of ours counts as that link.
  std::vector<char> model_disabled(static_cast<size_t>(link_count * link_count), 0);
  for (const auto& [a, b] : arm->disabledPairs()) {
    int ia = arm->linkIndex(a), ib = arm->linkIndex(b);
    if (ia < 0 || ib < 0) {
      for (int k = 0; k < link_count; ++k) {
        if (arm->links()[k].name == a) ia = k;
        if (arm->links()[k].name == b) ib = k;
      }
    }
    if (ia < 0 || ib < 0 || ia == ib) continue;
    model_disabled[ia * link_count + ib] = model_disabled[ib * link_count + ia] = 1;
  }
  // Pairs the caller names: link-link ones join the model's, link-body ones are kept for the
  // environment table below.
  std::vector<std::pair<int, int>> option_link_body;  // (link index, static index)
  auto staticIndex = [&](const std::string& name) {
    for (int s = 0; s < n_statics; ++s) {
      if (statics[s].object.name == name) return s;
    }
    return -1;
  };
  for (const auto& [a, b] : options.disabled_pairs) {
    const int ia = arm->linkIndex(a), ib = arm->linkIndex(b);
    if (ia >= 0 && ib >= 0) {
      if (ia != ib) model_disabled[ia * link_count + ib] = model_disabled[ib * link_count + ia] = 1;
    } else if (ia >= 0 && staticIndex(b) >= 0) {
      option_link_body.emplace_back(ia, staticIndex(b));
    } else if (ib >= 0 && staticIndex(a) >= 0) {
      option_link_body.emplace_back(ib, staticIndex(a));
    }
  }

  // Configurations that move only joint j (the others at 0), to find pairs touching at every
  // angle of the single joint between them.
  const int samples = std::max(2, options.always_touching_samples);
  auto jointSamples = [&](int j) {
    std::vector<Eigen::VectorXd> qs;
    const Joint& joint = arm->joints()[j];
    for (int k = 0; k < samples; ++k) {
      Eigen::VectorXd q = Eigen::VectorXd::Zero(dof);
      q[j] = joint.lower + (joint.upper - joint.lower) * k / (samples - 1);
      qs.push_back(q);
    }
    return qs;
  };
  Frame frame;
  auto touchesAlways = [&](const std::vector<Eigen::VectorXd>& qs,
                           const std::vector<double>& openings, int o, int s_or_o,
                           bool with_static) {
    for (const Eigen::VectorXd& q : qs) {
      for (double w : openings) {
        place(q, w, -1, Pose::Identity(), frame);
        const bool hit = with_static ? objectStaticCollides(frame, o, s_or_o)
                                     : objectPairCollides(frame, o, s_or_o);
        if (!hit) return false;
      }
    }
    return true;
  };

  for (int a = 0; a < n_objects; ++a) {
    for (int b = a + 1; b < n_objects; ++b) {
      if (objects[a].empty() || objects[b].empty()) continue;
      const bool a_link = a < link_count, b_link = b < link_count;
      const std::string& na = objects[a].name;
      const std::string& nb = objects[b].name;
      if (a_link && b_link) {
        if (b == a + 1) {
          disable(na, nb, "adjacent links");
          continue;
        }
        if (model_disabled[a * link_count + b]) {
          disable(na, nb, "disabled by the arm model (SRDF) or the caller");
          continue;
        }
      } else if (!a_link && !b_link) {
        disable(na, nb, "parts of the gripper");
        continue;
      } else {
        const int link = a_link ? a : b;
        const int box = a_link ? b : a;
        if (link == tool) {
          disable(na, nb, "gripper mounted on the tool link");
          continue;
        }
        if (link == tool - 1 && dof >= 1 &&
            touchesAlways(jointSamples(dof - 1), {gripper.openingMin(), gripper.openingMax()}, box,
                          link, false)) {
          disable(na, nb, "touching at every angle of joint " + arm->joints()[dof - 1].name);
          warnings.push_back("gripper box " + objects[box].name + " touches link " +
                             objects[link].name +
                             " at every angle of the last joint; the pair "
                             "is not checked");
          continue;
        }
      }
      self_pairs.emplace_back(a, b);
    }
  }

  env_enabled.assign(static_cast<size_t>(n_objects) * static_cast<size_t>(n_statics), 1);
  for (int o = 0; o < n_objects; ++o) {
    for (int s = 0; s < n_statics; ++s) {
      const std::string& no = objects[o].name;
      const std::string& ns = statics[s].object.name;
      if (objects[o].empty()) {
        env_enabled[o * n_statics + s] = 0;
        continue;
      }
      if (s == sensed_static) {
        // Seen in the V-area: every moving object but the root, which never moves there.
        env_enabled[o * n_statics + s] = o != 0;
        continue;
      }
      if (o == 0) {
        // The root link never moves: the answer is the same at every configuration.
        env_enabled[o * n_statics + s] = 0;
        place(Eigen::VectorXd::Zero(dof), gripper.openingMax(), -1, Pose::Identity(), frame);
        if (objectStaticCollides(frame, o, s)) {
          disable(no, ns, "root link touches the body (it never moves)");
          warnings.push_back("root link " + no + " intersects body " + ns +
                             "; the pair is not checked");
        } else {
          disable(no, ns, "root link does not move");
        }
        continue;
      }
      if (o == 1 && dof >= 1 &&
          touchesAlways(jointSamples(0), {gripper.openingMax()}, o, s, true)) {
        env_enabled[o * n_statics + s] = 0;
        disable(no, ns, "touching at every angle of joint " + arm->joints()[0].name);
        warnings.push_back("link " + no + " intersects body " + ns +
                           " at every angle of the first joint; the pair is not checked");
      }
    }
  }

  for (const auto& [link, body] : option_link_body) {
    if (!env_enabled[link * n_statics + body]) continue;
    env_enabled[link * n_statics + body] = 0;
    disable(objects[link].name, statics[body].object.name, "allowed by the caller");
  }

  // The held part sits between the fingers by definition; everything else is checked.
  for (int o = 0; o < n_objects; ++o) {
    if (objects[o].empty()) continue;
    if (o == gripper_first + Gripper::kFingerLeft || o == gripper_first + Gripper::kFingerRight) {
      continue;
    }
    held_partners.push_back(o);
  }
}

CollisionWorld::CollisionWorld(ArmModelPtr arm, Gripper gripper, const Scene& scene,
                               const CollisionWorldOptions& options) {
  auto impl = std::make_shared<Impl>(std::move(arm), std::move(gripper), options);
  impl->build(scene);
  impl_ = std::move(impl);
}

CollisionWorld::CollisionWorld(const CollisionWorld& like, const Scene& scene,
                               const CollisionWorldOptions& options) {
  auto impl = std::make_shared<Impl>(like.impl_->arm, like.impl_->gripper, options);
  impl->build(scene, like.impl_.get());
  impl_ = std::move(impl);
}

CollisionWorld::~CollisionWorld() = default;
CollisionWorld::CollisionWorld(const CollisionWorld&) = default;
CollisionWorld& CollisionWorld::operator=(const CollisionWorld&) = default;
CollisionWorld::CollisionWorld(CollisionWorld&&) noexcept = default;
CollisionWorld& CollisionWorld::operator=(CollisionWorld&&) noexcept = default;

const ArmModel& CollisionWorld::arm() const { return *impl_->arm; }
const ArmModelPtr& CollisionWorld::armPtr() const { return impl_->arm; }
const Gripper& CollisionWorld::gripper() const { return impl_->gripper; }

void CollisionWorld::setBodyPose(const std::string& body, const Pose& pose_world) {
  HANDEY_THROW_UNLESS(isFinite(pose_world), "", "pose", "pose of '" + body + "' is not finite");
  const Impl& w = *impl_;
  for (int s = 0; s < static_cast<int>(w.statics.size()); ++s) {
    if (s == w.sensed_static || w.statics[static_cast<size_t>(s)].object.name != body) continue;
    auto moved = std::make_shared<StaticBody>(w.bodyAt(bodies_.get(), s));
    moved->pose = pose_world;
    for (size_t j = 0; j < moved->object.geoms.size(); ++j) {
      moved->world_obbs[j] = transformObb(moved->pose, moved->object.geoms[j].obb);
    }
    moved->world_center = moved->pose * moved->object.sphere_center;
    bodies_ = Impl::withChanged(bodies_, w.statics.size(), s, std::move(moved));
    return;
  }
  throw InputError("", "body", "unknown or unmodelled body '" + body + "'");
}

std::shared_ptr<const CollisionWorld::Bodies> CollisionWorld::Impl::withChanged(
    const std::shared_ptr<const Bodies>& bodies, size_t count, int s,
    std::shared_ptr<const StaticBody> body) {
  // Copy on write: other handles of the same model keep seeing what they saw.
  auto changed = bodies ? std::make_shared<Bodies>(*bodies) : std::make_shared<Bodies>();
  changed->changed.resize(count);
  changed->changed[static_cast<size_t>(s)] = std::move(body);
  return changed;
}

std::vector<std::string> CollisionWorld::bodyNames() const {
  std::vector<std::string> names;
  for (int s = 0; s < static_cast<int>(impl_->statics.size()); ++s) {
    if (s != impl_->sensed_static) names.push_back(impl_->statics[s].object.name);
  }
  return names;
}

bool CollisionWorld::hasBody(const std::string& name) const {
  for (int s = 0; s < static_cast<int>(impl_->statics.size()); ++s) {
    if (s != impl_->sensed_static && impl_->statics[s].object.name == name) return true;
  }
  return false;
}

void CollisionWorld::setSensed(const SensedOccupancy& sensed) {
  bodies_ =
      Impl::withChanged(bodies_, impl_->statics.size(), impl_->sensed_static,
                        std::make_shared<StaticBody>(Impl::sensedStatic(sensed, std::string())));
}

int CollisionWorld::sensedBoxCount() const {
  return static_cast<int>(impl_->bodyAt(bodies_.get(), impl_->sensed_static).object.geoms.size());
}

const std::vector<CollisionWorld::DisabledPair>& CollisionWorld::disabledPairs() const {
  return impl_->disabled;
}

bool CollisionWorld::isDisabled(const std::string& a, const std::string& b) const {
  for (const DisabledPair& p : impl_->disabled) {
    if ((p.a == a && p.b == b) || (p.a == b && p.b == a)) return true;
  }
  return false;
}

const std::vector<std::string>& CollisionWorld::warnings() const { return impl_->warnings; }

CollisionWorld makeCollisionWorld(const Scene& scene, const CollisionWorldOptions& options) {
  return {loadSceneArm(scene), Gripper(scene.gripper), scene, options};
}

}  // namespace handey
