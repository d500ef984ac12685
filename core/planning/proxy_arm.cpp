// The 3+3 planner's approximate arm: its input checked, the pair tables derived from what each
// box stands for and the full model's tables, and its checks, which the collision module's
// pieces run.

#include "core/planning/proxy_arm.hpp"

#include <cstdlib>
#include <string>

#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"

namespace handey {

ProxyArmPtr makeProxy(const CollisionWorld& world, int last_link,
                      const std::vector<ProxyBox>& boxes) {
  const CollisionModelView model(world);
  const int n_objects = model.objectCount();
  const int n_statics = model.bodyCount();
  HANDEY_THROW_UNLESS(last_link >= 0 && last_link < model.linkCount(), "", "last_link",
                      "link index out of range [0, " + std::to_string(model.linkCount() - 1) +
                          "]: " + std::to_string(last_link));
  std::shared_ptr<ProxyArm> proxy(new ProxyArm());
  proxy->last_link_ = last_link;
  proxy->boxes_ = boxes;

  // What each box stands for: object indices (links, gripper boxes) and part indices.
  struct Stood {
    std::vector<int> objects, parts;
    bool all = false;  // stands_for empty
  };
  std::vector<Stood> stood(boxes.size());
  CollisionPieces::Tables tables;
  tables.bodies_out.assign(static_cast<size_t>(n_statics), 0);
  for (size_t b = 0; b < boxes.size(); ++b) {
    const ProxyBox& box = boxes[b];
    const std::string field = "boxes[" + std::to_string(b) + "]";
    HANDEY_THROW_UNLESS(box.link >= 0 && box.link <= last_link, "", field + ".link",
                        "link index out of range [0, " + std::to_string(last_link) +
                            "]: " + std::to_string(box.link));
    HANDEY_THROW_UNLESS(box.size.allFinite() && (box.size.array() > 0.0).all(), "", field + ".size",
                        "box size must be positive, got " + shortNumber(box.size.x(), 12) + " " +
                            shortNumber(box.size.y(), 12) + " " + shortNumber(box.size.z(), 12));
    HANDEY_THROW_UNLESS(isFinite(box.pose), "", field + ".pose", "pose is not finite");
    stood[b].all = box.stands_for.empty();
    for (const std::string& name : box.stands_for) {
      bool found = false;
      for (int o = 0; o < n_objects && !found; ++o) {
        if (model.objectName(o) == name) stood[b].objects.push_back(o), found = true;
      }
      for (int q = 0; q < model.partCount() && !found; ++q) {
        if (model.partName(q) == name) {
          stood[b].parts.push_back(q);
          tables.bodies_out[model.partBody(q)] = 1;
          found = true;
        }
      }
      HANDEY_THROW_UNLESS(found, "", field + ".stands_for", "unknown moving object '" + name + "'");
    }
  }
  const int n_slots = last_link + 1 + static_cast<int>(boxes.size());

  // The full model's self pairs as a table, the held part's partners as a flag per object.
  std::vector<char> self_table(static_cast<size_t>(n_objects * n_objects), 0);
  for (const auto& [a, b] : model.selfPairs())
    self_table[a * n_objects + b] = self_table[b * n_objects + a] = 1;
  std::vector<char> held_partner(static_cast<size_t>(n_objects), 0);
  for (int o : model.heldPartners()) held_partner[o] = 1;
  auto checkedAgainstObject = [&](const Stood& s, int other) {
    for (int o : s.objects) {
      if (self_table[o * n_objects + other]) return true;
    }
    for (size_t q = 0; q < s.parts.size(); ++q) {
      if (held_partner[other]) return true;
    }
    return false;
  };

  tables.environment.assign(static_cast<size_t>(n_slots) * static_cast<size_t>(n_statics), 0);
  for (int k = 0; k <= last_link; ++k) {
    for (int s = 0; s < n_statics; ++s) {
      tables.environment[k * n_statics + s] = model.environmentChecked(k, s);
    }
  }
  for (size_t b = 0; b < boxes.size(); ++b) {
    const int slot = last_link + 1 + static_cast<int>(b);
    for (int s = 0; s < n_statics; ++s) {
      bool on = stood[b].all || !stood[b].parts.empty();
      for (int o : stood[b].objects) on = on || model.environmentChecked(o, s);
      tables.environment[slot * n_statics + s] = on;
    }
  }

  for (const auto& [a, b] : model.selfPairs()) {
    if (a <= last_link && b <= last_link) tables.self_pairs.emplace_back(a, b);
  }
  for (size_t b = 0; b < boxes.size(); ++b) {
    const int slot = last_link + 1 + static_cast<int>(b);
    const int own = boxes[b].link;
    for (int k = 0; k <= last_link; ++k) {
      if (k == own || !model.objectHasGeometry(k)) continue;  // rigidly joined to its own link
      const bool on = stood[b].all ? std::abs(k - own) >= 2 : checkedAgainstObject(stood[b], k);
      if (on) tables.self_pairs.emplace_back(slot, k);
    }
    for (size_t c = 0; c < b; ++c) {
      if (boxes[c].link == own) continue;
      bool on = false;
      if (stood[b].all || stood[c].all) {
        on = std::abs(boxes[c].link - own) >= 2;
      } else {
        for (int o : stood[c].objects) on = on || checkedAgainstObject(stood[b], o);
        for (size_t q = 0; q < stood[c].parts.size(); ++q) {
          for (int o : stood[b].objects) on = on || held_partner[o];
        }
      }
      if (on) tables.self_pairs.emplace_back(slot, last_link + 1 + static_cast<int>(c));
    }
  }

  std::vector<AttachedBox> attached;
  attached.reserve(boxes.size());
  for (const ProxyBox& box : boxes) attached.push_back({box.name, box.link, box.pose, box.size});
  proxy->pieces_ = CollisionPieces::make(world, last_link, attached, std::move(tables));
  return proxy;
}

CollisionReport checkProxy(const CollisionWorld& world, const Eigen::VectorXd& q,
                           const ProxyArm& proxy, const CollisionQuery& query) {
  HANDEY_REQUIRE(proxy.pieces().madeBy(world), "the proxy was made by another collision world");
  return proxy.pieces().check(world, q, query);
}

CollisionReport checkProxy(const CollisionWorld& world, const Eigen::VectorXd& q, int last_link,
                           const std::vector<ProxyBox>& boxes, const CollisionQuery& query) {
  return checkProxy(world, q, *makeProxy(world, last_link, boxes), query);
}

SegmentReport checkProxySegment(const CollisionWorld& world, const Eigen::VectorXd& q_a,
                                const Eigen::VectorXd& q_b, const ProxyArm& proxy,
                                const SegmentQuery& query) {
  HANDEY_REQUIRE(proxy.pieces().madeBy(world), "the proxy was made by another collision world");
  return proxy.pieces().checkSegment(world, q_a, q_b, query);
}

}  // namespace handey
