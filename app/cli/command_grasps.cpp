// handey-cli grasps: every candidate grasp of a part where the scene has it, with its validity,
// reason, grasping range and approach direction; with a task step, the assembly back-projected
// into the part's frame; with a depth map, the approach path in the grasp plane of each of the
// first valid grasps. Exit 1 when no grasp is valid.

#include <Eigen/Geometry>
#include <cmath>

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/perception/depth_io.hpp"
#include "core/planning/approach_planner.hpp"
#include "core/planning/back_projection.hpp"
#include "core/planning/grasp_planner.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/solve_step.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {
Outcome runGrasps(const Args& args, std::ostream& err) {
  const std::string& scene_path = args.require("scene");
  const Scene scene = loadScene(scene_path);
  const std::string& part = args.require("part");
  const Body* body = &requirePart(scene, scene_path, part);
  if (!body->geometry->isClosed()) {
    throw InputError(body->shape.mesh_resolved.empty() ? scene_path : body->shape.mesh_resolved,
                     "part", "the mesh of '" + part + "' is not closed: no inside to grasp");
  }
  if (!(scene.gripper.opening_max > 0.0)) {
    throw InputError(scene_path, "gripper.opening",
                     "the gripper's opening is " + std::to_string(scene.gripper.opening_max) +
                         ": it cannot hold anything");
  }
  const double max_approach = args.number("approaches", 5.0);
  if (!(max_approach >= 0) || max_approach != std::floor(max_approach)) {
    throw InputError("", "--approaches", "must be a whole number >= 0");
  }

  GraspRequest request;
  request.part = body->geometry;
  request.part_name = part;
  request.part_pose = body->pose;
  request.gripper = scene.gripper;
  for (const Body& b : scene.bodies()) {
    if (b.name == part || b.geometry == nullptr) continue;
    request.obstacles.push_back({b.name, b.geometry, b.pose, false});
  }
  // Reachability: some branch of the arm's inverse kinematics puts the tool there.
  const ArmModelPtr arm = loadSceneArm(scene, /*load_meshes=*/false);
  const IkSolverPtr ik = IkSolver::create(arm);
  const Pose mount_inverse = scene.gripper.mount_pose.inverse();
  request.reachable = [&](const Pose& gripper_in_world) {
    return ik->solve(gripper_in_world * mount_inverse).ok();
  };

  Json back_projected = Json::array();
  if (args.has("task")) {
    const Task task = loadTask(args.require("task"));
    const double step_value = args.number("step", 0.0);
    const int step = static_cast<int>(step_value);
    if (step != step_value) throw InputError("", "--step", "must be a whole number");
    const SolveReport solved = solveStep(scene, task, step);
    if (solved.status == SolveReport::Status::Inconsistent) {
      err << "handey-cli grasps: the relations of step " << step
          << " are inconsistent: " << solved.conflict_reason << "\n";
      return {Json{{"status", "inconsistent_task"}, {"reason", solved.conflict_reason}}, 1};
    }
    const Gripper gripper(scene.gripper);
    for (GraspObstacle& o : backProject(scene, part, solved.pose_world, gripper.length())) {
      back_projected.push_back(o.name);
      request.obstacles.push_back(std::move(o));
    }
  } else if (args.has("step")) {
    throw InputError("", "--step", "goes with --task");
  }

  std::vector<Eigen::Vector3d> points;
  int assembly_points = 0;
  const bool has_depth = args.has("depth");
  if (has_depth != args.has("camera")) {
    throw InputError("", "--depth", "give both --depth D.png and --camera C.json");
  }
  if (has_depth) {
    const std::string& source = args.require("depth");
    const DepthMap map = readDepthArgs(args, scene);
    std::vector<Eigen::Vector3d> corners;
    for (const Eigen::Vector3d& v : body->geometry->vertices()) corners.push_back(body->pose * v);
    if (!anyInView(corners, map.camera())) {
      throw InputError(source, "depth",
                       "the depth map does not cover part '" + part + "': no approach obstacles");
    }
    points = depthMapPoints(map);
    // The back-projected bodies are obstacles of the approach too, near the part.
    Eigen::AlignedBox3d near;
    for (const Eigen::Vector3d& v : body->geometry->vertices()) near.extend(body->pose * v);
    const double reach = Gripper(scene.gripper).length() + 0.05;
    near.min().array() -= reach;
    near.max().array() += reach;
    for (const GraspObstacle& o : request.obstacles) {
      if (!o.assembly) continue;
      const std::vector<Eigen::Vector3d> extra = surfacePoints(*o.shape, o.pose, 0.002, near);
      assembly_points += static_cast<int>(extra.size());
      points.insert(points.end(), extra.begin(), extra.end());
    }
  }

  const GraspReport report = planGrasps(request);
  Json grasps = Json::array();
  int approaches = 0;
  for (size_t k = 0; k < report.grasps.size(); ++k) {
    const Grasp& g = report.grasps[k];
    Json range = Json::array();
    for (const AngleInterval& r : g.range) range.push_back(Json::array({r.lo, r.hi}));
    Json j = {{"index", static_cast<int>(k)},
              {"edge", g.edge},
              {"face", g.face},
              {"opposite_face", g.opposite_face},
              {"valid", g.valid},
              {"reason", toString(g.reason)},
              {"detail", g.detail},
              {"point", toJson(g.point)},
              {"axis", toJson(g.axis)},
              {"approach", toJson(g.approach)},
              {"width", g.width},
              {"pad_width", g.pad_width},
              {"pad_depth", g.pad_hi - g.pad_lo},
              {"shallow", g.shallow},
              {"range", range}};
    if (g.valid) {
      const Pose gripper_world = body->pose * g.gripperPose(g.theta, scene.gripper);
      j["theta"] = g.theta;
      j["approach_world"] = toJson(Eigen::Vector3d(gripper_world.linear().col(2)));
      j["gripper_pose_world"] = poseToJson(gripper_world);
      if (has_depth && approaches < static_cast<int>(max_approach)) {
        ++approaches;
        ApproachRequest rq;
        rq.gripper = scene.gripper;
        rq.points = points;
        rq.grasp = gripper_world * Gripper(scene.gripper).gripPoint();
        rq.opening = std::min(scene.gripper.opening_max, g.width + 0.01);
        rq.region = scene.v_area;
        const ApproachReport a = planApproach(rq);
        Json path = Json::array();
        for (const Pose& p : a.path) path.push_back(poseToJson(p));
        j["approach_path"] = {{"ok", a.ok},
                              {"reason", a.stage.reason},
                              {"path", path},
                              {"min_clearance", a.ok ? a.min_clearance : 0.0},
                              {"escapes", a.escapes},
                              {"trapped", a.trapped},
                              {"time_ms", a.stage.timing.total_ms}};
      }
    }
    grasps.push_back(std::move(j));
  }
  err << "handey-cli grasps: " << report.valid_count << " valid of " << report.grasps.size()
      << " candidates for " << part << " in " << report.stage.timing.total_ms << " ms\n";
  Json out = {{"status", report.valid_count > 0 ? "ok" : "no_grasp"},
              {"part", part},
              {"candidates", static_cast<int>(report.grasps.size())},
              {"valid_count", report.valid_count},
              {"back_projected", back_projected},
              {"approach_obstacle_points",
               {{"depth", static_cast<int>(points.size()) - assembly_points},
                {"assembly", assembly_points}}},
              {"grasps", grasps},
              {"time_ms", report.stage.timing.total_ms}};
  return {out, report.valid_count > 0 ? 0 : 1};
}

}  // namespace handey::cli
