// The real 5-part beam assembly (ASAP): relations read off the assembled state, solved from
// the initial state, must hold exactly and give back the assembled pose where nothing is free.

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/geometry/polyhedron.hpp"
#include "core/relations/relation_solver.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// config.json poses: [x, y, z, rx, ry, rz], extrinsic XYZ Euler angles = R = Rz Ry Rx.
Pose configPose(const nlohmann::json& v) {
  auto at = [&](int i) { return v.at(i).get<double>(); };
  return poseFromXyzRpy(Eigen::Vector3d(at(0), at(1), at(2)), Eigen::Vector3d(at(3), at(4), at(5)));
}

// Face pairs of A (at a_in_b) and B whose planes coincide within `tolerance` units, with
// parallel or opposite normals: coplanar or against relations, as an operator would state
// them (no offsets). Faces too small to be picked (fillet facets) are left out.
std::vector<Relation> readRelations(const Polyhedron& a, const Pose& a_in_b, const Polyhedron& b,
                                    double tolerance, double min_area) {
  std::vector<Relation> out;
  for (const Face& fa : a.faces()) {
    if (fa.area < min_area) continue;
    const Eigen::Vector3d na = a_in_b.linear() * fa.normal;
    const Eigen::Vector3d ca = a_in_b * fa.centroid;
    for (const Face& fb : b.faces()) {
      if (fb.area < min_area) continue;
      const double cosine = na.dot(fb.normal);
      if (std::abs(cosine) < 1.0 - 1e-8) continue;
      if (std::abs(fb.normal.dot(ca) - fb.offset) > tolerance) continue;
      Relation r;
      r.type = cosine < 0 ? RelationType::Against : RelationType::Coplanar;
      r.a.face = fa.index;
      r.b.face = fb.index;
      r.origin = "beam assembly";
      out.push_back(r);
    }
  }
  return out;
}

// How far the relations are from holding at the file's own assembled pose.
double inherentAngle(const Polyhedron& a, const Polyhedron& b, const Pose& a_in_b,
                     const std::vector<Relation>& relations) {
  double worst = 0.0;
  for (const Relation& r : relations) {
    const Eigen::Vector3d na = a_in_b.linear() * a.faces()[*r.a.face].normal;
    const Eigen::Vector3d nb = b.faces()[*r.b.face].normal;
    const double sign = r.type == RelationType::Against ? -1.0 : 1.0;
    worst = std::max(worst, std::atan2(na.cross(sign * nb).norm(), na.dot(sign * nb)));
  }
  return worst;
}
double inherentDistance(const Polyhedron& a, const Polyhedron& b, const Pose& a_in_b,
                        const std::vector<Relation>& relations) {
  double worst = 0.0;
  for (const Relation& r : relations) {
    const Face& fb = b.faces()[*r.b.face];
    worst = std::max(worst,
                     std::abs(fb.normal.dot(a_in_b * a.faces()[*r.a.face].centroid) - fb.offset));
  }
  return worst;
}

// The exactly axis-aligned faces of the posts and the base (bottom on the base's top, the
// post's end flush with the base's underside) are exactly consistent: 1e-9 holds there.
TEST(BeamAssembly, ExactlyConsistentRelationsHoldToOneNanometreInTheirUnits) {
  HANDEY_SHARED_DATA_OR_SKIP(dir, "assembly/asap_beam");
  std::ifstream in(dir + "/config.json");
  const nlohmann::json config = nlohmann::json::parse(in);
  const Polyhedron base = Polyhedron::loadMesh(dir + "/6.obj");
  const Polyhedron post = Polyhedron::loadMesh(dir + "/2.obj");
  const Pose assembled =
      configPose(config["6"]["final_state"]).inverse() * configPose(config["2"]["final_state"]);
  std::vector<Relation> relations;
  for (const Relation& r : readRelations(post, assembled, base, 0.01, 0.05)) {
    const Eigen::Vector3d na = post.faces()[*r.a.face].normal;
    if (std::abs(std::abs(na.z()) - 1.0) < 1e-15) relations.push_back(r);
  }
  ASSERT_GE(relations.size(), 1u);
  SolveRequest request;
  request.part_a = &post;
  request.part_b = &base;
  request.relations = {relations.front()};
  request.reference =
      configPose(config["6"]["final_state"]).inverse() * configPose(config["2"]["initial_state"]);
  request.check_contact = false;
  const SolveReport report = solveRelations(request);
  ASSERT_EQ(report.status, SolveReport::Status::Underconstrained);
  EXPECT_LT(report.residuals[0].angle, 1e-9);
  EXPECT_LT(report.residuals[0].distance, 1e-9);
}

TEST(BeamAssembly, RelationsReadOffTheAssemblyReproduceIt) {
  HANDEY_SHARED_DATA_OR_SKIP(dir, "assembly/asap_beam");
  std::ifstream in(dir + "/config.json");
  const nlohmann::json config = nlohmann::json::parse(in);
  const Polyhedron base = Polyhedron::loadMesh(dir + "/6.obj");
  ASSERT_TRUE(base.isClosed());
  const Pose base_final = configPose(config["6"]["final_state"]);
  int determined = 0, with_relations = 0;
  for (const char* id : {"0", "1", "2", "3"}) {
    SCOPED_TRACE(std::string("part ") + id);
    const Polyhedron part = Polyhedron::loadMesh(dir + "/" + id + ".obj");
    ASSERT_TRUE(part.isClosed());
    const Pose assembled = base_final.inverse() * configPose(config[id]["final_state"]);
    const Pose initial = base_final.inverse() * configPose(config[id]["initial_state"]);
    SolveRequest request;
    request.part_a = &part;
    request.part_b = &base;
    request.relations = readRelations(part, assembled, base, 0.01, 0.05);
    request.reference = initial;
    request.check_contact = false;
    if (request.relations.empty()) continue;  // a part that does not touch the base's planes
    ++with_relations;
    const SolveReport report = solveRelations(request);
    ASSERT_NE(report.status, SolveReport::Status::Inconsistent)
        << report.conflict_reason << " (" << report.conflicts.size() << " relations)";
    // The relations hold as well as the data lets them: to 1e-9 where they are exactly
    // consistent, and never worse than at the file's own assembled pose (its faces are
    // written with 8 digits, so tapered faces of peg and hole disagree by ~5e-7 rad).
    const double data_angle = inherentAngle(part, base, assembled, request.relations);
    const double data_distance = inherentDistance(part, base, assembled, request.relations);
    for (size_t i = 0; i < report.residuals.size(); ++i) {
      EXPECT_LE(report.residuals[i].angle, std::max(1e-9, data_angle)) << "relation " << i;
      EXPECT_LE(report.residuals[i].distance, std::max(1e-9, data_distance)) << "relation " << i;
    }
    if (report.status == SolveReport::Status::Ok) {
      ++determined;
      // The file's poses are rounded (1.570796 for pi/2, 4 decimals of position), and its
      // planes coincide to 0.01 units: "exactly" is as exact as the data.
      EXPECT_LT((report.pose_rel.translation() - assembled.translation()).norm(), 1e-4);
      EXPECT_LT(rotationDistance(report.pose_rel, assembled), 1e-5);
    } else {
      // What is free must be free in the assembled state too: the assembled pose, moved
      // along the free translations, satisfies the relations, so it differs from the
      // solution only along them.
      Eigen::Vector3d diff = assembled.translation() - report.pose_rel.translation();
      for (const auto& dof : report.free_dof) {
        if (dof.kind == FreeDof::Kind::Translation) diff -= diff.dot(dof.axis) * dof.axis;
      }
      EXPECT_LT(diff.norm(), 0.01);
    }
  }
  EXPECT_GT(with_relations, 0);
  std::cout << with_relations << " parts with relations, " << determined << " fully determined\n";
}

}  // namespace
}  // namespace handey
