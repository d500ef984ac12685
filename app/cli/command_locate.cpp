// handey-cli locate: finds a part of the scene in a depth map (PNG + BOP camera JSON, or an
// organized PCD) by hypothesize and verify; prints the pose in the camera (BOP convention:
// cam_R_m2c row-major, cam_t_m2c in mm) and in the world, its score and the matched edges.
// Exit 1 when the part is not found (with the best score seen), never an invented pose.
// When the map leaves distinct poses open (alternatives), it says how to take a second look
// (the turn and the part's motion); --second-depth/--second-camera/--second-motion give the map
// taken after that motion, and the answer is the candidate it shows.

#include <Eigen/Geometry>
#include <memory>

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/perception/capture_frame.hpp"
#include "core/perception/depth_io.hpp"
#include "core/perception/localizer.hpp"
#include "core/perception/map_quality.hpp"
#include "core/perception/occupancy.hpp"
#include "core/perception/second_look.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {
namespace {

Json hypothesisJson(const PoseHypothesis& h) {
  Json rot = Json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rot.push_back(h.model_in_camera.linear()(r, c));
  const Eigen::Vector3d t_mm = h.model_in_camera.translation() * 1000.0;
  return Json{{"cam_R_m2c", rot},
              {"cam_t_m2c", toJson(t_mm)},
              {"pose_world", poseToJson(h.model_in_world)},
              {"score", h.score},
              {"pixels", Json{{"predicted", h.predicted},
                              {"explained", h.explained},
                              {"violated", h.violated},
                              {"occluded", h.occluded}}}};
}

// The corners and centre of the search region: one must project into the image, or the part
// cannot be seen.
std::vector<Eigen::Vector3d> regionPoints(const SearchRegion& region) {
  std::vector<Eigen::Vector3d> points{0.5 * (region.min + region.max)};
  for (int k = 0; k < 8; ++k) {
    points.emplace_back((k & 1) ? region.max.x() : region.min.x(),
                        (k & 2) ? region.max.y() : region.min.y(),
                        (k & 4) ? region.max.z() : region.min.z());
  }
  return points;
}

}  // namespace

Outcome runLocate(const Args& args, std::ostream& err) {
  const std::string& scene_path = args.require("scene");
  const Scene scene = loadScene(scene_path);
  const std::string& part = args.require("part");
  const Body* body = &requirePart(scene, scene_path, part);
  const bool has_depth = args.has("depth") || args.has("bop-scene"), has_cloud = args.has("cloud");
  if (has_depth == has_cloud) {
    throw InputError("", "--depth", "give either --depth D.png --camera C.json or --cloud X.pcd");
  }
  DepthMap map;
  std::string source;
  const CameraModel sensor = CameraModel::fromRangeFinder(scene.range_finder);
  bool sensor_sized = false;
  if (has_depth) {
    source = args.has("bop-scene") ? args.require("bop-scene") : args.require("depth");
    map = readDepthArgs(args, scene);
  } else {
    if (args.has("camera")) throw InputError("", "--camera", "goes with --depth, not --cloud");
    source = args.require("cloud");
    // The scene's range finder supplies the intrinsics and pose when the cloud has its size
    // and --frame scene asks for its world.
    const DepthMap probe = readPcd(source);
    sensor_sized = probe.width() == sensor.width && probe.height() == sensor.height;
    map = sensor_sized ? readPcd(source, &sensor) : probe;
  }
  // The world the map is placed in: the scene's (the camera file's pose, or the scene's range
  // finder for a cloud of its size), one built on the support plane the map shows (a capture
  // of another program, which has no world frame), or the camera's own.
  const std::string frame_kind = args.get("frame").value_or(has_cloud ? "plane" : "scene");
  if (frame_kind != "scene" && frame_kind != "plane" && frame_kind != "camera") {
    throw InputError("", "--frame", "must be scene, plane or camera, got '" + frame_kind + "'");
  }
  if (has_cloud && frame_kind == "scene" && !sensor_sized) {
    throw InputError(source, "WIDTH",
                     "--frame scene takes the scene's range finder as the cloud's camera, but the "
                     "cloud is " +
                         std::to_string(map.width()) + " x " + std::to_string(map.height()) +
                         " and the range finder " + std::to_string(sensor.width) + " x " +
                         std::to_string(sensor.height));
  }
  std::optional<CaptureFrame> capture;
  if (frame_kind == "plane") {
    capture = frameFromSupport(map);
    if (!capture->found) {
      throw InputError(source, "support plane",
                       capture->reason +
                           ": no world frame can be built on it (--frame camera searches the "
                           "whole map in the camera's frame)");
    }
    map = inCaptureFrame(map, *capture);
  } else if (frame_kind == "camera") {
    map.setCameraPose(Pose::Identity());
  }

  LocateOptions options;
  // The map's own noise, measured on its planar patches; the scene's figure is the prior for
  // a map too broken up to measure.
  const NoiseEstimate noise = estimateDepthNoise(map);
  const double prior = scene.range_finder.noise_sigma;
  options.noise_sigma = std::max(noise.ok ? noise.sigma : prior, 5e-4);
  // The table the map shows against the scene's (a calibrated camera in the scene's frame).
  const TableCheck table = frame_kind == "scene" ? checkTable(map, scene) : TableCheck{};
  if (table.warn) err << "handey-cli locate: calibration: " << table.message << "\n";
  const double seed = args.number("seed", 1.0);
  if (seed < 0 || seed != static_cast<double>(static_cast<uint64_t>(seed))) {
    throw InputError("", "--seed", "must be a whole number >= 0");
  }
  options.seed = static_cast<uint64_t>(seed);
  if (args.flag("resting") && args.flag("no-region")) {
    throw InputError("", "--resting",
                     "needs the V-area (its floor is the table): drop --no-region");
  }
  if (frame_kind == "camera" && !args.flag("no-region")) {
    throw InputError("", "--frame",
                     "camera: the camera's frame has no V-area to search; add --no-region");
  }
  if (!args.flag("no-region")) {
    const AxisBox& v = capture ? capture->v_area : scene.v_area;
    if (!((v.max - v.min).array() > 0).all()) {
      throw InputError(scene_path, "v_area",
                       "the scene has no V-area to search; pass --no-region to search the map");
    }
    options.use_region = true;
    options.region = {v.min, v.max};
    options.resting_on_support = args.flag("resting");
    if (!anyInView(regionPoints(options.region), map.camera())) {
      throw InputError(source, "v_area",
                       "part '" + part +
                           "' is out of view: the scene's V-area does not project "
                           "into the depth map's image");
    }
  }

  const bool second_map =
      args.has("second-depth") || args.has("second-camera") || args.has("second-motion");
  DepthMap second;
  Pose second_motion = Pose::Identity();
  if (second_map) {
    second = readDepthPng(args.require("second-depth"), args.require("second-camera"));
    second_motion = args.pose("second-motion");
    if (!second_motion.matrix().allFinite()) {
      throw InputError("", "--second-motion", "is not finite");
    }
  }

  const Localizer localizer(body->geometry);
  const LocateReport report = localizer.locate(map, options);

  // The answer and its alternatives, and what a second look can say of them.
  std::vector<const PoseHypothesis*> candidates;
  if (report.found) {
    candidates.push_back(&report.best);
    for (const PoseHypothesis& h : report.alternatives) candidates.push_back(&h);
  }
  std::vector<Pose> candidate_poses;
  for (const PoseHypothesis* h : candidates) candidate_poses.push_back(h->model_in_world);
  Json look = nullptr;
  std::vector<int> open;  // candidates still open, by index
  for (size_t k = 0; k < candidates.size(); ++k) open.push_back(static_cast<int>(k));
  if (candidates.size() > 1) {
    const int distinct = distinctPoses(candidate_poses, localizer.symmetries());
    look = Json{{"distinct_poses", distinct}};
    if (distinct > 1 && options.use_region && frame_kind == "scene") {
      // Only turns the scene's arm can show, holding the part from above as the answer has it.
      SecondLookOptions plan_options =
          lookOptionsFor(scene, localizer, map, options.region, candidate_poses.front());
      plan_options.held.clear();  // render-depth --move shows the part alone
      look["reach_checked"] = static_cast<bool>(plan_options.feasible);
      const SecondLookPlan plan =
          planSecondLook(localizer, candidate_poses, map.camera(), plan_options);
      look["informative"] = plan.informative;
      look["pairs"] = plan.pairs;
      look["pairs_told_apart"] = plan.pairs_told_apart;
      look["turns_unreachable"] = plan.turns_infeasible;
      if (plan.informative) {
        look["turn"] = plan.turn;
        look["show_point"] = toJson(plan_options.show_point);
        look["motion"] = poseToJson(plan.motion);
        look["difference_px"] = plan.difference_px;
      }
    }
  }
  if (second_map && report.found) {
    ResolveOptions resolve;
    resolve.noise_sigma = options.noise_sigma;
    const SecondLookVerdict verdict =
        resolveSecondLook(localizer, candidate_poses, second_motion, second, resolve);
    open = verdict.remaining;
    if (look.is_null()) look = Json::object();
    look["result"] = Json{{"remaining", verdict.remaining},
                          {"settled", verdict.decisive},
                          {"cost", verdict.cost},
                          {"pixels", verdict.pixels},
                          {"source", args.require("second-depth")}};
  }

  // The answer: the first candidate still open (the map's best unless a second look ruled it
  // out), with its own matches.
  const PoseHypothesis& answer = report.found ? *candidates[open.front()] : report.best;
  Json matches = Json::array();
  for (const SegmentMatch& m : answer.matches) {
    if (m.segment < 0 || m.segment >= static_cast<int>(report.segments.size())) continue;
    const Segment3& s = report.segments[m.segment];
    matches.push_back(Json{{"segment", m.segment},
                           {"edge", m.edge},
                           {"kind", edgeKindName(s.kind)},
                           {"segment_p0_camera", toJson(s.p0)},
                           {"segment_p1_camera", toJson(s.p1)},
                           {"length", s.length()},
                           {"residual", s.residual}});
  }
  Json out = Json::object();
  out["status"] = report.found ? "found" : "not_found";
  out["part"] = part;
  out["source"] = source;
  if (report.found) {
    const Json best = hypothesisJson(answer);
    for (auto it = best.begin(); it != best.end(); ++it) out[it.key()] = it.value();
    out["matches"] = matches;
    // The same pose through each symmetry of the part (listed by the localizer for its best).
    Json equivalent = Json::array();
    if (&answer == &report.best) {
      for (const PoseHypothesis& h : report.equivalent) equivalent.push_back(hypothesisJson(h));
    }
    out["equivalent"] = equivalent;
    Json alternatives = Json::array();
    for (size_t k = 1; k < open.size(); ++k) {
      alternatives.push_back(hypothesisJson(*candidates[open[k]]));
    }
    out["alternatives"] = alternatives;
    if (!look.is_null()) out["second_look"] = look;
    if (args.flag("occupancy")) {
      // What else the map shows, with the part where it was found: the planner's obstacles.
      Scene believed = scene;
      believed.setPose(part, answer.model_in_world);
      OccupancyOptions occupancy;
      occupancy.noise_sigma = scene.range_finder.noise_sigma;
      occupancy.located = {part};
      occupancy.source = source;
      const SensedOccupancy sensed = buildOccupancy(map, believed, occupancy);
      Json boxes = Json::array();
      for (const auto& b : sensed.boxes) {
        boxes.push_back(Json::array({b[0], b[1], b[2], b[3], b[4], b[5]}));
      }
      out["occupancy"] = Json{{"boxes", boxes},
                              {"clutter_pixels", sensed.clutter_pixels},
                              {"unseen_columns", sensed.unseen_columns},
                              {"cell", sensed.cell},
                              {"padding", sensed.padding},
                              {"policy", sensed.policy},
                              {"note", sensed.note}};
    }
  } else {
    out["reason"] = report.stage.reason;
  }
  if (capture) {
    const SupportPlane& plane = capture->plane;
    out["world_frame"] =
        Json{{"from", "support plane"},
             {"note",
              "the capture has no world frame: the table is the dominant plane (z = 0, z up), "
              "the V-area the region above it where the objects are"},
             {"plane_rms", plane.rms},
             {"plane_inliers", static_cast<int>(plane.inliers.size())},
             {"camera_pose", poseToJson(map.camera().pose)},
             {"v_area",
              Json{{"min", toJson(capture->v_area.min)}, {"max", toJson(capture->v_area.max)}}}};
  } else {
    out["world_frame"] = Json{{"from", frame_kind == "camera" ? "camera" : "scene"}};
  }
  out["noise"] =
      Json{{"estimated", noise.ok}, {"sigma", noise.sigma},        {"at_depth", noise.depth},
           {"prior", prior},        {"used", options.noise_sigma}, {"note", noise.note}};
  if (table.seen) {
    out["calibration"] = Json{{"table_offset", table.offset},
                              {"table_tilt", table.tilt},
                              {"warning", table.warn},
                              {"message", table.message}};
  }
  out["best_score_seen"] = report.best_score_seen;
  out["symmetries"] = static_cast<int>(localizer.symmetries().size());
  out["segments"] = static_cast<int>(report.segments.size());
  out["hypotheses"] =
      Json{{"generated", report.hypotheses_generated}, {"verified", report.hypotheses_verified}};
  const StageTiming& timing = report.stage.timing;
  out["timing_ms"] = Json{{"edges", timing.phase("edges")},
                          {"match", timing.phase("match")},
                          {"verify", timing.phase("verify")},
                          {"total", timing.total_ms}};
  if (look.is_object() && look.contains("result")) {
    err << "handey-cli locate: the second map leaves " << open.size() << " of " << candidates.size()
        << " candidate poses" << (open.size() == 1 ? " (settled)" : " (not settled: look again)")
        << "\n";
  } else if (look.is_object() && look.value("informative", false)) {
    err << "handey-cli locate: the map leaves " << look.at("distinct_poses")
        << " distinct poses open; a second look (" << look.at("turn").get<std::string>()
        << ") tells them apart\n";
  }
  if (report.found) {
    err << "handey-cli locate: found " << part << " (score " << answer.score << ", "
        << answer.matches.size() << " matched edges) in " << report.stage.timing.total_ms
        << " ms\n";
  } else {
    err << "handey-cli locate: " << part << " not found: " << report.stage.reason << "\n";
  }
  return {out, report.found ? 0 : 1};
}

}  // namespace handey::cli
