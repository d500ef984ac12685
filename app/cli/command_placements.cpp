// handey-cli placements: the stable placements of a part (faces of its convex hull it rests on
// without tipping), each with its stability margin and whether it fits in the regrasp area.

#include <algorithm>
#include <cmath>

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/planning/placements.hpp"
#include "core/planning/regrasp_planner.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

Outcome runPlacements(const Args& args, std::ostream& err) {
  const std::string& scene_path = args.require("scene");
  const Scene scene = loadScene(scene_path);
  const std::string& part = args.require("part");
  const Body& body = requirePart(scene, scene_path, part);
  const std::string source =
      body.shape.mesh_resolved.empty() ? scene_path : body.shape.mesh_resolved;
  const std::vector<Placement> placements = computePlacements(*body.geometry, source);

  const AxisBox& area = scene.regrasp_area;
  const Eigen::Vector3d spot = regraspSpot(area);
  const Polyhedron hull = body.geometry->convexHull();
  const RegraspOptions defaults;
  const int samples =
      static_cast<int>(std::lround(2.0 * 3.14159265358979323846 / defaults.resolution));
  Json list = Json::array();
  int stable = 0;
  for (const Placement& p : placements) {
    stable += p.stable ? 1 : 0;
    const std::vector<char> fits =
        fittingPhis(p, hull.vertices(), area, spot, samples, defaults.lift);
    const int fitting = static_cast<int>(std::count(fits.begin(), fits.end(), 1));
    Json outline = Json::array();
    for (const Eigen::Vector3d& v : p.outline) outline.push_back(toJson(v));
    list.push_back({{"index", p.index},
                    {"stable", p.stable},
                    {"margin", p.margin},
                    {"normal", toJson(p.normal)},
                    {"com_height", p.com_height},
                    {"area", p.area},
                    {"touching_faces", p.touching_faces},
                    {"outline", outline},
                    {"fits_regrasp_area", fitting > 0},
                    {"fitting_phi_samples", fitting},
                    {"phi_samples", samples},
                    {"pose_on_table", poseToJson(placementPose(p, 0.0, spot))}});
  }
  if (stable == 0) err << "handey-cli placements: part '" << part << "' has no stable placement\n";
  return {Json{{"part", part},
               {"center_of_mass", toJson(body.geometry->centerOfMass())},
               {"stable_count", stable},
               {"placements", list}},
          stable > 0 ? 0 : 1};
}

}  // namespace handey::cli
