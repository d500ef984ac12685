// handey-cli faces: the planar faces and edges of a part (as numbered for task files).

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

namespace {

Json facesJson(const Polyhedron& poly) {
  Json faces = Json::array();
  for (const Face& f : poly.faces()) {
    Json loops = Json::array();
    for (const Loop& loop : f.outline) {
      Json points = Json::array();
      for (const auto& p : loop) points.push_back(toJson(p));
      loops.push_back(std::move(points));
    }
    faces.push_back({{"index", f.index},
                     {"normal", toJson(f.normal)},
                     {"offset", f.offset},
                     {"centroid", toJson(f.centroid)},
                     {"area", f.area},
                     {"triangles", f.triangles.size()},
                     {"outline", std::move(loops)}});
  }
  Json edges = Json::array();
  for (const Edge& e : poly.edges()) {
    edges.push_back({{"index", e.index},
                     {"faces", {e.face_a, e.face_b}},
                     {"p0", toJson(e.p0)},
                     {"p1", toJson(e.p1)},
                     {"length", e.length()},
                     {"dihedral", e.dihedral},
                     {"convex", e.convex}});
  }
  return {{"source", poly.source()},
          {"triangles", poly.triangles().size()},
          {"vertices", poly.vertices().size()},
          {"faces", std::move(faces)},
          {"edges", std::move(edges)},
          {"volume", poly.volume()},
          {"surface_area", poly.surfaceArea()},
          {"center_of_mass", toJson(poly.centerOfMass())},
          {"closed", poly.isClosed()}};
}

}  // namespace

Outcome runFaces(const Args& args, std::ostream& err) {
  PolyhedronPtr poly;
  std::string what;
  if (args.has("mesh")) {
    if (args.has("scene") || args.has("part")) {
      throw InputError("", "--mesh", "give either --mesh FILE or --scene S --part NAME, not both");
    }
    const double scale = args.number("scale", 1.0);
    if (!(scale >= 1e-6 && scale <= 1e6)) {
      throw InputError("", "--scale", "must be between 1e-6 and 1e6, got " + *args.get("scale"));
    }
    poly = std::make_shared<Polyhedron>(Polyhedron::loadMesh(args.require("mesh"), scale));
    what = args.require("mesh");
  } else {
    if (args.has("scale")) throw InputError("", "--scale", "only with --mesh");
    const std::string& scene_path = args.require("scene");
    const std::string& part = args.require("part");
    const Scene scene = loadScene(scene_path);
    const Body* body = scene.findBody(part);
    if (!body) throw InputError(scene_path, "--part", "no body named '" + part + "' in the scene");
    poly = body->geometry;
    what = scene_path + ": body '" + part + "'";
  }
  // Faces and edges only mean something on a closed surface.
  poly->requireClosed("faces");
  // Nor do a volume and a centre of mass on one that crosses itself.
  poly->requireNoSelfIntersection("triangles");
  err << "handey-cli faces: " << what << ": " << poly->faces().size() << " faces, "
      << poly->edges().size() << " edges\n";
  return {facesJson(*poly), 0};
}

}  // namespace handey::cli
