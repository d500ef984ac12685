// The collision module's check of pieces of a caller's making (collision_pieces.hpp): the
// model's tables read through CollisionModelView, links and boxes placed on the links, tested
// with the world's shapes and bodies under the caller's tables, and their lever arms for the
// segment check.

#include "core/collision/collision_pieces.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/collision/collision_world_internal.hpp"
#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"

namespace handey {

using detail::appendCorners;
using detail::boxGeom;
using detail::distanceToAxis;
using detail::finishObject;
using detail::forGeomsNear;
using detail::Geom;
using detail::geomsCollide;
using detail::geomsDistance;
using detail::Object;
using detail::sampleStraight;
using detail::sphereMissesObb;
using detail::spheresApart;
using detail::StaticBody;

// ---- CollisionModelView -------------------------------------------------------------------

CollisionModelView::CollisionModelView(const CollisionWorld& world) : world_(&world) {}
int CollisionModelView::linkCount() const { return world_->impl_->link_count; }
int CollisionModelView::objectCount() const {
  return static_cast<int>(world_->impl_->objects.size());
}
const std::string& CollisionModelView::objectName(int object) const {
  return world_->impl_->objects[static_cast<size_t>(object)].name;
}
bool CollisionModelView::objectHasGeometry(int object) const {
  return !world_->impl_->objects[static_cast<size_t>(object)].empty();
}
int CollisionModelView::partCount() const { return static_cast<int>(world_->impl_->parts.size()); }
const std::string& CollisionModelView::partName(int part) const {
  return world_->impl_->parts[static_cast<size_t>(part)].object.name;
}
int CollisionModelView::partBody(int part) const {
  return world_->impl_->parts[static_cast<size_t>(part)].static_index;
}
int CollisionModelView::bodyCount() const {
  return static_cast<int>(world_->impl_->statics.size());
}
const std::vector<std::pair<int, int>>& CollisionModelView::selfPairs() const {
  return world_->impl_->self_pairs;
}
const std::vector<int>& CollisionModelView::heldPartners() const {
  return world_->impl_->held_partners;
}
bool CollisionModelView::environmentChecked(int object, int body) const {
  const CollisionWorld::Impl& w = *world_->impl_;
  return w.env_enabled[static_cast<size_t>(object) * w.statics.size() +
                       static_cast<size_t>(body)] != 0;
}

// ---- CollisionPieces ----------------------------------------------------------------------

namespace {

// Per-query scratch kept per thread, per slot (links 0..last_link, then one per box).
struct PieceFrame {
  std::vector<Pose> link_poses;
  std::vector<Pose> owners;            // per slot
  std::vector<std::vector<Obb>> obbs;  // per slot, per geom, world frame
  std::vector<char> ignored;           // per static body
};

// Two placed objects, every pair of their geoms that the bounds do not part (b's world boxes
// given: a body's are kept, a slot's are placed per query).
bool placedCollide(const Object& a, const Pose& pa, const std::vector<Obb>& obbs_a, const Object& b,
                   const Pose& pb, const std::vector<Obb>& obbs_b) {
  const Eigen::Vector3d ca = pa * a.sphere_center;
  if (spheresApart(ca, a.sphere_radius, pb * b.sphere_center, b.sphere_radius)) return false;
  for (size_t j = 0; j < b.geoms.size(); ++j) {
    if (sphereMissesObb(ca, a.sphere_radius, obbs_b[j])) continue;
    for (size_t i = 0; i < a.geoms.size(); ++i) {
      if (geomsCollide(a.geoms[i], pa, obbs_a[i], b.geoms[j], pb, obbs_b[j])) return true;
    }
  }
  return false;
}

}  // namespace

struct CollisionPieces::Impl {
  std::shared_ptr<const CollisionWorld::Impl> model;  // the model that made it (the slots point
                                                      // into it), kept alive
  int last_link = 0;
  std::vector<Object> box_objects;
  std::vector<const Object*> slot_object;
  std::vector<int> slot_link;    // the link whose frame the slot follows
  std::vector<Pose> slot_local;  // pose of the slot's owner frame in that link's frame
  std::vector<std::string> slot_name;
  std::vector<char> env;                        // [slot * statics + s]
  std::vector<char> static_out;                 // per static body: left out
  std::vector<std::pair<int, int>> self_pairs;  // slots
  Eigen::VectorXd lever;
  int slots() const { return static_cast<int>(slot_object.size()); }
};

CollisionPieces::CollisionPieces() : impl_(std::make_unique<Impl>()) {}
CollisionPieces::~CollisionPieces() = default;

bool CollisionPieces::madeBy(const CollisionWorld& world) const {
  return impl_->model.get() == world.impl_.get();
}
const Eigen::VectorXd& CollisionPieces::leverArms() const { return impl_->lever; }
std::vector<std::pair<std::string, std::string>> CollisionPieces::selfPairs() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& [a, b] : impl_->self_pairs) {
    out.emplace_back(impl_->slot_name[a], impl_->slot_name[b]);
  }
  return out;
}

CollisionPiecesPtr CollisionPieces::make(const CollisionWorld& world, int last_link,
                                         const std::vector<AttachedBox>& boxes, Tables tables) {
  const CollisionWorld::Impl& w = *world.impl_;
  const int n_statics = static_cast<int>(w.statics.size());
  const int dof = w.arm->dof();
  HANDEY_REQUIRE(last_link >= 0 && last_link < w.link_count, "last link out of range");
  for (const AttachedBox& box : boxes) {
    HANDEY_REQUIRE(box.link >= 0 && box.link <= last_link, "box on a link beyond the last one");
    HANDEY_REQUIRE(box.size.allFinite() && (box.size.array() > 0.0).all(), "box size not positive");
    HANDEY_REQUIRE(isFinite(box.pose), "box pose not finite");
  }
  const int n_slots = last_link + 1 + static_cast<int>(boxes.size());
  HANDEY_REQUIRE(
      tables.environment.size() == static_cast<size_t>(n_slots) * static_cast<size_t>(n_statics),
      "environment table of the wrong size");
  HANDEY_REQUIRE(tables.bodies_out.size() == static_cast<size_t>(n_statics),
                 "bodies_out of the wrong size");
  for (const auto& [a, b] : tables.self_pairs) {
    HANDEY_REQUIRE(a >= 0 && a < n_slots && b >= 0 && b < n_slots, "self pair out of range");
  }
  std::shared_ptr<CollisionPieces> pieces(new CollisionPieces());
  Impl& p = *pieces->impl_;
  p.model = world.impl_;
  p.last_link = last_link;
  for (const AttachedBox& box : boxes) {
    Object object;
    object.name = box.name;
    object.geoms.push_back(boxGeom(box.size, Pose::Identity()));
    finishObject(object);
    p.box_objects.push_back(std::move(object));
  }
  for (int k = 0; k <= last_link; ++k) {
    p.slot_object.push_back(&w.objects[k]);
    p.slot_link.push_back(k);
    p.slot_local.push_back(Pose::Identity());
    p.slot_name.push_back(w.objects[k].name);
  }
  for (size_t b = 0; b < boxes.size(); ++b) {
    p.slot_object.push_back(&p.box_objects[b]);
    p.slot_link.push_back(boxes[b].link);
    p.slot_local.push_back(boxes[b].pose);
    p.slot_name.push_back(boxes[b].name);
  }
  p.env = std::move(tables.environment);
  p.static_out = std::move(tables.bodies_out);
  p.self_pairs = std::move(tables.self_pairs);

  // Lever arms as in CollisionWorld::Impl::leverArms, over links 1..last_link and the boxes.
  const auto& joints = w.arm->joints();
  std::vector<double> own_reach(static_cast<size_t>(last_link) + 2, 0.0);
  std::vector<double> own_axis(static_cast<size_t>(std::max(dof, 1)), 0.0);
  for (int k = 1; k <= last_link; ++k) {
    own_reach[k] = w.own_reach[k];
    own_axis[k - 1] = w.own_axis[k - 1];
  }
  for (const AttachedBox& box : boxes) {
    if (box.link == 0) continue;  // the root never moves
    Obb obb;
    obb.half = 0.5 * box.size;
    std::vector<Eigen::Vector3d> corners;
    appendCorners(box.pose, obb, corners);
    for (const Eigen::Vector3d& c : corners) {
      own_reach[box.link] = std::max(own_reach[box.link], c.norm());
      own_axis[box.link - 1] =
          std::max(own_axis[box.link - 1], distanceToAxis(c, joints[box.link - 1].axis));
    }
  }
  std::vector<double> reach(static_cast<size_t>(last_link) + 2, 0.0);
  for (int k = last_link; k >= 1; --k) {
    reach[k] = own_reach[k];
    if (k < last_link) {
      reach[k] = std::max(reach[k], joints[k].origin.translation().norm() + reach[k + 1]);
    }
  }
  p.lever = Eigen::VectorXd::Zero(dof);
  for (int j = 0; j < last_link; ++j) {
    double value = own_axis[j];
    if (j + 1 < last_link) {
      value = std::max(
          value, distanceToAxis(joints[j + 1].origin.translation(), joints[j].axis) + reach[j + 2]);
    }
    p.lever[j] = value;
  }
  return pieces;
}

CollisionReport CollisionPieces::check(const CollisionWorld& world, const Eigen::VectorXd& q,
                                       const CollisionQuery& query) const {
  const CollisionWorld::Impl& w = *world.impl_;
  const CollisionWorld::Bodies* bodies = world.bodies_.get();
  const Impl& p = *impl_;
  HANDEY_REQUIRE(madeBy(world), "the pieces were made by another collision world");
  w.checkQ(q, "q");
  thread_local PieceFrame frame;
  w.resolveIgnored(query.ignore_bodies, frame.ignored);
  // Poses of the slots: links as they are, boxes on their links.
  w.arm->linkPoses(q, frame.link_poses);
  const int n_slots = p.slots();
  frame.owners.resize(static_cast<size_t>(n_slots));
  frame.obbs.resize(static_cast<size_t>(n_slots));
  for (int i = 0; i < n_slots; ++i) {
    frame.owners[i] =
        i <= p.last_link ? frame.link_poses[i] : frame.link_poses[p.slot_link[i]] * p.slot_local[i];
    std::vector<Obb>& obbs = frame.obbs[i];
    obbs.clear();
    for (const Geom& g : p.slot_object[i]->geoms)
      obbs.push_back(transformObb(frame.owners[i], g.obb));
  }
  const int n_statics = static_cast<int>(w.statics.size());
  auto usable = [&](int s) { return !frame.ignored[s] && !p.static_out[s]; };
  auto collides = [&](int a, int b) {
    return placedCollide(*p.slot_object[a], frame.owners[a], frame.obbs[a], *p.slot_object[b],
                         frame.owners[b], frame.obbs[b]);
  };
  auto collidesStatic = [&](int a, int s) {
    const StaticBody& body = w.bodyAt(bodies, s);
    if (!body.grid) {
      return placedCollide(*p.slot_object[a], frame.owners[a], frame.obbs[a], body.object,
                           body.pose, body.world_obbs);
    }
    const Object& oa = *p.slot_object[a];
    const Eigen::Vector3d ca = frame.owners[a] * oa.sphere_center;
    return forGeomsNear(body, ca, oa.sphere_radius, [&](size_t j) {
      if (sphereMissesObb(ca, oa.sphere_radius, body.world_obbs[j])) return false;
      for (size_t i = 0; i < oa.geoms.size(); ++i) {
        if (geomsCollide(oa.geoms[i], frame.owners[a], frame.obbs[a][i], body.object.geoms[j],
                         body.pose, body.world_obbs[j])) {
          return true;
        }
      }
      return false;
    });
  };

  CollisionReport report;
  auto hit = [&](const std::string& a, const std::string& b) {
    report.collision = true;
    report.pairs.emplace_back(a, b);
    return !query.all_pairs;
  };
  bool done = false;
  if (query.environment) {
    // The boxes first: they stand for the hand and the held part, where contact usually is.
    for (int a = n_slots - 1; a >= 0 && !done; --a) {
      if (p.slot_object[a]->empty()) continue;
      for (int s = 0; s < n_statics && !done; ++s) {
        if (!p.env[a * n_statics + s] || !usable(s)) continue;
        if (collidesStatic(a, s)) done = hit(p.slot_name[a], w.statics[s].object.name);
      }
    }
  }
  if (query.self) {
    for (size_t i = 0; i < p.self_pairs.size() && !done; ++i) {
      const auto [a, b] = p.self_pairs[i];
      if (collides(a, b)) done = hit(p.slot_name[a], p.slot_name[b]);
    }
  }
  if (!query.want_clearance) return report;
  if (report.collision) {
    report.clearance = 0.0;
    report.closest_pair = report.pairs.front();
    return report;
  }
  // Clearance: pairs by increasing lower bound (bounding spheres, then boxes), exact distances
  // until the bound exceeds the best distance found.
  struct Candidate {
    double bound;
    int a, other;
    bool is_static;
    int gi, gj;
  };
  std::vector<Candidate> candidates;
  const double limit = query.clearance_limit;
  auto consider = [&](int a, int other, bool is_static) {
    const Object& oa = *p.slot_object[a];
    const Object& ob = is_static ? w.bodyAt(bodies, other).object : *p.slot_object[other];
    if (oa.empty() || ob.empty()) return;
    const Pose& pb = is_static ? w.bodyAt(bodies, other).pose : frame.owners[other];
    const double sphere_gap = (frame.owners[a] * oa.sphere_center - pb * ob.sphere_center).norm() -
                              oa.sphere_radius - ob.sphere_radius;
    if (sphere_gap >= limit) return;
    const auto pairWith = [&](size_t j) {
      for (size_t i = 0; i < oa.geoms.size(); ++i) {
        const Obb& obb_b = is_static ? w.bodyAt(bodies, other).world_obbs[j] : frame.obbs[other][j];
        const double bound = std::max({0.0, sphere_gap, obbGap(frame.obbs[a][i], obb_b)});
        if (bound < limit) {
          candidates.push_back(
              {bound, a, other, is_static, static_cast<int>(i), static_cast<int>(j)});
        }
      }
      return false;
    };
    if (is_static) {
      forGeomsNear(w.bodyAt(bodies, other), frame.owners[a] * oa.sphere_center,
                   oa.sphere_radius + limit, pairWith);
    } else {
      for (size_t j = 0; j < ob.geoms.size(); ++j) pairWith(j);
    }
  };
  if (query.environment) {
    for (int a = 0; a < n_slots; ++a) {
      for (int s = 0; s < n_statics; ++s) {
        if (p.env[a * n_statics + s] && usable(s)) consider(a, s, true);
      }
    }
  }
  if (query.self) {
    for (const auto& [a, b] : p.self_pairs) consider(a, b, false);
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& x, const Candidate& y) { return x.bound < y.bound; });
  double best = limit;
  for (const Candidate& c : candidates) {
    if (c.bound >= best) break;
    const Object& oa = *p.slot_object[c.a];
    const Object& ob = c.is_static ? w.bodyAt(bodies, c.other).object : *p.slot_object[c.other];
    const Pose& pb = c.is_static ? w.bodyAt(bodies, c.other).pose : frame.owners[c.other];
    const double d = geomsDistance(oa.geoms[c.gi], frame.owners[c.a], ob.geoms[c.gj], pb);
    if (d < best) {
      best = d;
      report.closest_pair = {p.slot_name[c.a],
                             c.is_static ? w.statics[c.other].object.name : p.slot_name[c.other]};
    }
  }
  report.clearance = best;
  return report;
}

SegmentReport CollisionPieces::checkSegment(const CollisionWorld& world, const Eigen::VectorXd& q_a,
                                            const Eigen::VectorXd& q_b,
                                            const SegmentQuery& query) const {
  const CollisionWorld::Impl& w = *world.impl_;
  HANDEY_REQUIRE(madeBy(world), "the pieces were made by another collision world");
  w.checkQ(q_a, "q_a");
  w.checkQ(q_b, "q_b");
  HANDEY_THROW_UNLESS(std::isfinite(query.resolution) && query.resolution > 0.0, "", "resolution",
                      "must be positive, got " + shortNumber(query.resolution, 12));
  CollisionQuery point;
  point.self = query.self;
  point.environment = query.environment;
  point.ignore_bodies = query.ignore_bodies;
  const double bound = impl_->lever.dot((q_b - q_a).cwiseAbs());
  return sampleStraight(q_a, q_b, bound, query, [&](const Eigen::VectorXd& q, CollisionReport& r) {
    r = check(world, q, point);
    return r.collision;
  });
}

}  // namespace handey
