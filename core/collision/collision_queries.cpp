// One configuration against the collision world: the query's input checked, the moving
// objects placed, the enabled pairs tested (the environment, then the self pairs), the
// clearance, the deepest reach into the sensed occupancy, and the objects beyond a link with
// the corners that enclose them (what the 3+3 planner's approximate arm is built from).

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/collision/collision_world.hpp"
#include "core/collision/collision_world_internal.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"

namespace handey {

using detail::appendCorners;
using detail::forGeomsNear;
using detail::Geom;
using detail::geomsCollide;
using detail::geomsDistance;
using detail::Object;
using detail::sphereMissesObb;
using detail::spheresApart;
using detail::StaticBody;

namespace {

Eigen::Vector3d sphereCenterWorld(const Pose& owner, const Object& o) {
  return owner * o.sphere_center;
}

// The least overlap of two boxes over the 15 separating axes: how far one must move to leave
// the other (0 when they are apart).
double obbPenetration(const Obb& a, const Obb& b) {
  std::vector<Eigen::Vector3d> axes;
  for (int k = 0; k < 3; ++k) {
    axes.push_back(a.rotation.col(k));
    axes.push_back(b.rotation.col(k));
    for (int l = 0; l < 3; ++l) {
      const Eigen::Vector3d c = a.rotation.col(k).cross(b.rotation.col(l));
      if (c.norm() > 1e-9) axes.push_back(c.normalized());
    }
  }
  const Eigen::Vector3d d = b.center - a.center;
  double least = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& axis : axes) {
    const double ra = (a.rotation.transpose() * axis).cwiseAbs().dot(a.half);
    const double rb = (b.rotation.transpose() * axis).cwiseAbs().dot(b.half);
    least = std::min(least, ra + rb - std::abs(axis.dot(d)));
  }
  return std::max(0.0, least);
}

}  // namespace

void CollisionWorld::Impl::checkQ(const Eigen::VectorXd& q, const std::string& field) const {
  HANDEY_THROW_UNLESS(
      q.size() == arm->dof(), "", field,
      "expected " + std::to_string(arm->dof()) + " joint values, got " + std::to_string(q.size()));
  for (int i = 0; i < q.size(); ++i) {
    HANDEY_THROW_UNLESS(std::isfinite(q[i]), "", field + "[" + std::to_string(i) + "]",
                        "joint value is not finite: " + shortNumber(q[i], 12));
  }
}

void CollisionWorld::Impl::resolveHeld(const std::optional<HeldPart>& held, int& part_index) const {
  part_index = -1;
  if (!held) return;
  for (size_t p = 0; p < parts.size(); ++p) {
    if (parts[p].object.name == held->name) {
      part_index = static_cast<int>(p);
      break;
    }
  }
  HANDEY_THROW_UNLESS(part_index >= 0, "", "held",
                      "'" + held->name + "' is not a part of the scene");
  HANDEY_THROW_UNLESS(isFinite(held->in_tool), "", "held.in_tool",
                      "pose of the held part is not finite");
}

void CollisionWorld::Impl::resolveIgnored(const std::vector<std::string>& names,
                                          std::vector<char>& ignored) const {
  ignored.assign(statics.size(), 0);
  for (const std::string& name : names) {
    bool found = false;
    for (size_t s = 0; s < statics.size(); ++s) {
      if (statics[s].object.name == name) ignored[s] = 1, found = true;
    }
    HANDEY_THROW_UNLESS(found, "", "ignore_bodies", "unknown or unmodelled body '" + name + "'");
  }
}

void CollisionWorld::Impl::place(const Eigen::VectorXd& q, double opening, int part_index,
                                 const Pose& in_tool, Frame& frame) const {
  arm->linkPoses(q, frame.link_poses);
  const int n_objects = static_cast<int>(objects.size());
  frame.owners.resize(objects.size() + 1);
  frame.obbs.resize(objects.size() + 1);
  for (int k = 0; k < link_count; ++k) frame.owners[k] = frame.link_poses[k];
  const Pose tool = frame.link_poses.back() * arm->toolOffset();
  const Pose g = tool * gripper.mountPose();
  const double w = gripper.clampOpening(opening);
  for (int b = 0; b < 4; ++b) frame.owners[gripper_first + b] = g * gripper.boxPose(b, w);
  frame.held = nullptr;
  frame.held_static = -1;
  if (part_index >= 0) {
    frame.held = &parts[part_index].object;
    frame.held_static = parts[part_index].static_index;
    frame.owners[n_objects] = tool * in_tool;
  }
  for (int o = 0; o <= n_objects; ++o) {
    const Object* object = o < n_objects ? &objects[o] : frame.held;
    std::vector<Obb>& obbs = frame.obbs[o];
    obbs.clear();
    if (!object) continue;
    for (const Geom& geom : object->geoms) obbs.push_back(transformObb(frame.owners[o], geom.obb));
  }
}

bool CollisionWorld::Impl::objectPairCollides(const Frame& frame, int o1, int o2) const {
  const Object& a = objectAt(frame, o1);
  const Object& b = objectAt(frame, o2);
  const Pose& pa = frame.owners[o1];
  const Pose& pb = frame.owners[o2];
  if (spheresApart(sphereCenterWorld(pa, a), a.sphere_radius, sphereCenterWorld(pb, b),
                   b.sphere_radius)) {
    return false;
  }
  for (size_t i = 0; i < a.geoms.size(); ++i) {
    for (size_t j = 0; j < b.geoms.size(); ++j) {
      if (geomsCollide(a.geoms[i], pa, frame.obbs[o1][i], b.geoms[j], pb, frame.obbs[o2][j])) {
        return true;
      }
    }
  }
  return false;
}

bool CollisionWorld::Impl::objectStaticCollides(const Frame& frame, int o, int s) const {
  const Object& a = objectAt(frame, o);
  const StaticBody& body = bodyAt(frame.bodies, s);
  const Pose& pa = frame.owners[o];
  const Eigen::Vector3d ca = sphereCenterWorld(pa, a);
  if (spheresApart(ca, a.sphere_radius, body.world_center, body.object.sphere_radius)) {
    return false;
  }
  return forGeomsNear(body, ca, a.sphere_radius, [&](size_t j) {
    // The object's sphere against each box of the body: tight for big flat bodies.
    if (sphereMissesObb(ca, a.sphere_radius, body.world_obbs[j])) return false;
    for (size_t i = 0; i < a.geoms.size(); ++i) {
      if (geomsCollide(a.geoms[i], pa, frame.obbs[o][i], body.object.geoms[j], body.pose,
                       body.world_obbs[j])) {
        return true;
      }
    }
    return false;
  });
}

bool CollisionWorld::Impl::checkPlaced(const Frame& frame, bool self, bool environment,
                                       bool all_pairs, CollisionReport& report) const {
  const int n_objects = static_cast<int>(objects.size());
  const int n_statics = static_cast<int>(statics.size());
  const int held = n_objects;
  auto hit = [&](int o, const std::string& other) {
    report.collision = true;
    report.pairs.emplace_back(objectAt(frame, o).name, other);
    return !all_pairs;
  };
  if (environment) {
    auto staticUsable = [&](int s) { return !frame.ignored[s] && s != frame.held_static; };
    // The gripper and held part first: they are where contact usually happens.
    for (int o = n_objects; o >= 0; --o) {
      if (o == held && !frame.held) continue;
      for (int s = 0; s < n_statics; ++s) {
        if (!staticUsable(s)) continue;
        if (o != held && !env_enabled[o * n_statics + s]) continue;
        if (objectStaticCollides(frame, o, s) && hit(o, statics[s].object.name)) return true;
      }
    }
  }
  if (self) {
    if (frame.held) {
      for (int o : held_partners) {
        if (objectPairCollides(frame, held, o) && hit(held, objects[o].name)) return true;
      }
    }
    for (const auto& [a, b] : self_pairs) {
      if (objectPairCollides(frame, a, b) && hit(a, objects[b].name)) return true;
    }
  }
  return report.collision;
}

void CollisionWorld::Impl::clearance(const Frame& frame, const CollisionQuery& query,
                                     CollisionReport& report) const {
  const int n_objects = static_cast<int>(objects.size());
  const int n_statics = static_cast<int>(statics.size());
  const int held = n_objects;
  struct Candidate {
    double bound;
    int o;      // moving object
    int other;  // object index, or static index when is_static
    bool is_static;
    int gi, gj;
  };
  std::vector<Candidate> candidates;
  const double limit = query.clearance_limit;
  auto consider = [&](int o, int other, bool is_static) {
    const Object& a = objectAt(frame, o);
    const Object& b = is_static ? bodyAt(frame.bodies, other).object : objectAt(frame, other);
    const Pose& pb = is_static ? bodyAt(frame.bodies, other).pose : frame.owners[other];
    const double sphere_gap =
        (sphereCenterWorld(frame.owners[o], a) - pb * b.sphere_center).norm() - a.sphere_radius -
        b.sphere_radius;
    if (sphere_gap >= limit) return;
    const auto pairWith = [&](size_t j) {
      for (size_t i = 0; i < a.geoms.size(); ++i) {
        const Obb& obb_b =
            is_static ? bodyAt(frame.bodies, other).world_obbs[j] : frame.obbs[other][j];
        const double bound = std::max({0.0, sphere_gap, obbGap(frame.obbs[o][i], obb_b)});
        if (bound < limit) {
          candidates.push_back(
              {bound, o, other, is_static, static_cast<int>(i), static_cast<int>(j)});
        }
      }
      return false;
    };
    if (is_static) {
      forGeomsNear(bodyAt(frame.bodies, other), sphereCenterWorld(frame.owners[o], a),
                   a.sphere_radius + limit, pairWith);
    } else {
      for (size_t j = 0; j < b.geoms.size(); ++j) pairWith(j);
    }
  };
  if (query.environment) {
    for (int o = 0; o <= n_objects; ++o) {
      if (o == held && !frame.held) continue;
      for (int s = 0; s < n_statics; ++s) {
        if (frame.ignored[s] || s == frame.held_static) continue;
        if (o != held && !env_enabled[o * n_statics + s]) continue;
        consider(o, s, true);
      }
    }
  }
  if (query.self) {
    if (frame.held) {
      for (int o : held_partners) consider(held, o, false);
    }
    for (const auto& [a, b] : self_pairs) consider(a, b, false);
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& x, const Candidate& y) { return x.bound < y.bound; });
  double best = limit;
  for (const Candidate& c : candidates) {
    if (c.bound >= best) break;  // every later pair is at least this far apart
    const Object& a = objectAt(frame, c.o);
    const Geom& ga = a.geoms[c.gi];
    const Geom& gb = c.is_static ? bodyAt(frame.bodies, c.other).object.geoms[c.gj]
                                 : objectAt(frame, c.other).geoms[c.gj];
    const Pose& pb = c.is_static ? bodyAt(frame.bodies, c.other).pose : frame.owners[c.other];
    const double d = geomsDistance(ga, frame.owners[c.o], gb, pb);
    if (d < best) {
      best = d;
      report.closest_pair = {
          a.name, c.is_static ? statics[c.other].object.name : objectAt(frame, c.other).name};
    }
  }
  report.clearance = best;
}

CollisionReport CollisionWorld::check(const Eigen::VectorXd& q, double opening,
                                      const std::optional<HeldPart>& held,
                                      const CollisionQuery& query) const {
  impl_->checkQ(q, "q");
  thread_local Impl::Frame frame;
  frame.bodies = bodies_.get();
  int part_index = -1;
  impl_->resolveHeld(held, part_index);
  impl_->resolveIgnored(query.ignore_bodies, frame.ignored);
  impl_->place(q, opening, part_index, held ? held->in_tool : Pose::Identity(), frame);
  CollisionReport report;
  impl_->checkPlaced(frame, query.self, query.environment, query.all_pairs, report);
  if (query.want_clearance) {
    if (report.collision) {
      report.clearance = 0.0;
      report.closest_pair = report.pairs.front();
    } else {
      impl_->clearance(frame, query, report);
    }
  }
  return report;
}

std::optional<SensedContact> CollisionWorld::sensedContact(
    const Eigen::VectorXd& q, double opening, const std::optional<HeldPart>& held) const {
  const Impl& w = *impl_;
  w.checkQ(q, "q");
  thread_local Impl::Frame frame;
  frame.bodies = bodies_.get();
  int part_index = -1;
  w.resolveHeld(held, part_index);
  w.place(q, opening, part_index, held ? held->in_tool : Pose::Identity(), frame);
  const StaticBody& body = w.bodyAt(bodies_.get(), w.sensed_static);
  const int n_objects = static_cast<int>(w.objects.size());
  std::optional<SensedContact> deepest;
  for (int o = 0; o <= n_objects; ++o) {
    if (o == n_objects && !frame.held) continue;
    if (o < n_objects && !w.env_enabled[o * static_cast<int>(w.statics.size()) + w.sensed_static])
      continue;
    const Object& a = w.objectAt(frame, o);
    const Pose& pa = frame.owners[o];
    const Eigen::Vector3d ca = pa * a.sphere_center;
    forGeomsNear(body, ca, a.sphere_radius, [&](size_t j) {
      if (sphereMissesObb(ca, a.sphere_radius, body.world_obbs[j])) return false;
      for (size_t i = 0; i < a.geoms.size(); ++i) {
        const Geom& g = a.geoms[i];
        if (!geomsCollide(g, pa, frame.obbs[o][i], body.object.geoms[j], body.pose,
                          body.world_obbs[j])) {
          continue;
        }
        const Obb& box = body.world_obbs[j];
        double depth = 0.0;
        if (!g.hull) {
          // A box (the gripper's, or a box body held): the exact penetration depth, the least
          // overlap over the separating axes.
          depth = obbPenetration(frame.obbs[o][i], box);
        } else {
          // A mesh: how deep its hull's deepest vertex lies in the box, or the box's deepest
          // corner in its hull.
          for (const Eigen::Vector3d& v : g.hull->vertices) {
            const Eigen::Vector3d local =
                box.rotation.transpose() * (pa * (g.local * v) - box.center);
            depth = std::max(depth, (box.half - local.cwiseAbs()).minCoeff());
          }
          std::vector<Eigen::Vector3d> corners;
          appendCorners(Pose::Identity(), box, corners);
          const Pose to_shape = (pa * g.local).inverse();
          for (const Eigen::Vector3d& c : corners) {
            const Eigen::Vector3d x = to_shape * c;
            double inside = std::numeric_limits<double>::infinity();
            for (const Eigen::Vector4d& plane : g.hull->planes) {
              inside = std::min(inside, plane[3] - plane.head<3>().dot(x));
            }
            depth = std::max(depth, inside);
          }
        }
        if (!deepest || depth > deepest->depth) {
          deepest = SensedContact{a.name, static_cast<int>(j), depth};
        }
      }
      return false;
    });
  }
  return deepest;
}

std::vector<std::string> CollisionWorld::distalObjects(int link,
                                                       const std::optional<HeldPart>& held) const {
  const Impl& w = *impl_;
  HANDEY_THROW_UNLESS(link >= 0 && link < w.link_count, "", "link",
                      "link index out of range: " + std::to_string(link));
  int part_index = -1;
  w.resolveHeld(held, part_index);
  std::vector<std::string> names;
  for (int o = link + 1; o < static_cast<int>(w.objects.size()); ++o) {
    if (!w.objects[o].empty()) names.push_back(w.objects[o].name);
  }
  if (part_index >= 0) names.push_back(w.parts[part_index].object.name);
  return names;
}

void CollisionWorld::distalCorners(const Eigen::VectorXd& q, int link, double opening,
                                   const std::optional<HeldPart>& held,
                                   std::vector<Eigen::Vector3d>& out) const {
  const Impl& w = *impl_;
  w.checkQ(q, "q");
  HANDEY_THROW_UNLESS(link >= 0 && link < w.link_count, "", "link",
                      "link index out of range: " + std::to_string(link));
  int part_index = -1;
  w.resolveHeld(held, part_index);
  const double width = w.gripper.clampOpening(opening);
  thread_local std::vector<Pose> poses;
  w.arm->linkPoses(q, poses);
  const Pose to_link = poses[link].inverse();
  for (int k = link + 1; k < w.link_count; ++k) {
    const Pose rel = to_link * poses[k];
    for (const Geom& g : w.objects[k].geoms) appendCorners(rel, g.obb, out);
  }
  const Pose tool = to_link * poses.back() * w.arm->toolOffset();
  const Pose mount = tool * w.gripper.mountPose();
  for (int b = 0; b < 4; ++b) {
    const Object& box = w.objects[w.gripper_first + b];
    if (box.empty()) continue;
    const Pose owner = mount * w.gripper.boxPose(b, width);
    for (const Geom& g : box.geoms) appendCorners(owner, g.obb, out);
  }
  if (part_index >= 0) {
    const Pose owner = tool * held->in_tool;
    for (const Geom& g : w.parts[part_index].object.geoms) appendCorners(owner, g.obb, out);
  }
}

}  // namespace handey
