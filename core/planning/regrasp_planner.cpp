#include "core/planning/regrasp_planner.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <set>
#include <sstream>

#include "core/common/contract.hpp"
#include "core/common/digest.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/robot/gripper.hpp"
#include "core/world/scene_digest.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;

// The grasping range holds theta (a sample, compared with a little slack: the range's ends are
// samples of the grasp planner, computed another way).
bool inRange(const Grasp& grasp, double theta) {
  constexpr double kSlack = 1e-9;
  return grasp.range.empty()
             ? false
             : std::any_of(grasp.range.begin(), grasp.range.end(), [&](const AngleInterval& r) {
                 return r.contains(theta) || r.contains(theta + kSlack) ||
                        r.contains(theta - kSlack);
               });
}

// The middle of the longest circular run of set entries; -1 when none is set.
int middleOfLongestRun(const std::vector<char>& set) {
  const int n = static_cast<int>(set.size());
  if (std::all_of(set.begin(), set.end(), [](char c) { return c != 0; })) return n / 2;
  int best = -1, best_length = 0;
  for (int start = 0; start < n; ++start) {
    if (!set[static_cast<size_t>(start)] || set[static_cast<size_t>((start + n - 1) % n)]) continue;
    int length = 0;
    while (length < n && set[static_cast<size_t>((start + length) % n)]) ++length;
    if (length > best_length) {
      best_length = length;
      best = (start + length / 2) % n;
    }
  }
  return best;
}

void validateOptions(const RegraspOptions& options, const std::string& source) {
  if (!std::isfinite(options.resolution) || !(options.resolution > 0.0)) {
    throw InputError(source, "resolution",
                     "must be a positive angle, not " + shortNumber(options.resolution, 4));
  }
  const double steps = kTwoPi / options.resolution;
  if (std::abs(steps - std::round(steps)) > 1e-6 || std::round(steps) > 3600) {
    throw InputError(source, "resolution",
                     "360 degrees must be a whole number (at most 3600) of steps of " +
                         shortNumber(options.resolution * 180.0 / kPi, 4) + " degrees");
  }
  if (!std::isfinite(options.lift) || options.lift < 0.0) {
    throw InputError(source, "lift",
                     "must be a distance >= 0, not " + shortNumber(options.lift, 4));
  }
}

const Body& regraspPart(const Scene& scene, const std::string& part) {
  const Body* body = scene.findBody(part);
  if (body == nullptr) throw InputError(scene.source, "part", "no body named '" + part + "'");
  if (body->role != BodyRole::Part || body->geometry == nullptr) {
    throw InputError(scene.source, "part", "body '" + part + "' is not a part (role part)");
  }
  return *body;
}

std::string meshSource(const Scene& scene, const Body& body) {
  return body.shape.mesh_resolved.empty() ? scene.source : body.shape.mesh_resolved;
}

double jointDistance(const IkJoints& a, const IkJoints& b) { return (a - b).norm(); }

// The first IK branch of the tool pose at which the arm holding the part (or, without a held
// part, the arm and gripper with the part ignored) collides with nothing; `first` is tried
// before the others (the branch that worked at the previous sample usually works again).
class ArmTester {
 public:
  // `modelled_only`: what the sensor saw is left out (the graph is the workcell's, shared by
  // tasks; the interpreter checks each put-down and pick-up it takes against the sensed boxes).
  ArmTester(const CollisionWorld& world, const IkSolver& ik, std::string part,
            RegraspGraph::Stats* stats, bool modelled_only)
      : world_(world), ik_(ik), part_(std::move(part)), stats_(stats) {
    mount_inverse_ = world.gripper().mountPose().inverse();
    for (const std::string& name : world.bodyNames()) bodies_.insert(name);
    bodies_.insert(kSensedBodyName);
    if (modelled_only) ignored_.push_back(kSensedBodyName);
  }

  // Arm with the held part at `part_world` and the gripper at `gripper_world`.
  std::optional<IkJoints> holding(const Pose& gripper_world, const Pose& part_world, double opening,
                                  int* first) const {
    const Pose tool = gripper_world * mount_inverse_;
    const HeldPart held{part_, tool.inverse() * part_world};
    return solve(tool, opening, held, first);
  }

  // Arm and gripper at `gripper_world`, the part's own body ignored (it rests in the
  // fingers, where the scene has it or at its goal).
  std::optional<IkJoints> reaching(const Pose& gripper_world, double opening) const {
    int first = 0;
    return solve(gripper_world * mount_inverse_, opening, std::nullopt, &first);
  }

 private:
  std::optional<IkJoints> solve(const Pose& tool, double opening,
                                const std::optional<HeldPart>& held, int* first) const {
    if (stats_ != nullptr) ++stats_->ik_calls;
    const IkSolutions solutions = ik_.solve(tool);
    if (!solutions.ok()) return std::nullopt;
    const int n = static_cast<int>(solutions.size());
    CollisionQuery query;
    query.ignore_bodies = ignored_;
    if (!held) query.ignore_bodies.push_back(part_);
    for (int k = 0; k < n; ++k) {
      const int branch = (*first + k) % n;
      const IkJoints& q = solutions.solutions[static_cast<size_t>(branch)];
      if (stats_ != nullptr) ++stats_->collision_checks;
      const CollisionReport report = world_.check(q, opening, held, query);
      if (!report.collision) {
        *first = branch;
        return q;
      }
      // The gripper and the part are where they are on every branch: when one of them hits a
      // modelled body, so does every other branch.
      const auto& [moving, other] = report.pairs.front();
      const bool hand = moving.rfind("gripper/", 0) == 0 || (held && moving == held->name);
      if (hand && bodies_.count(other)) break;
    }
    return std::nullopt;
  }

  const CollisionWorld& world_;
  const IkSolver& ik_;
  std::string part_;
  RegraspGraph::Stats* stats_;
  Pose mount_inverse_ = Pose::Identity();
  std::set<std::string> bodies_;  // the modelled bodies (the environment)
  std::vector<std::string> ignored_;
};

// The opening at which the gripper holds a grasp.
double holdingOpening(const Gripper& gripper, const Grasp& grasp) {
  return std::clamp(grasp.width, gripper.openingMin(), gripper.openingMax());
}

// Lowest point (z in the table frame) of the gripper's boxes held at `gripper_in_table`.
double lowestGripperPoint(const Gripper& gripper, const Pose& gripper_in_table, double opening) {
  double lowest = std::numeric_limits<double>::infinity();
  for (const GripperBox& box : gripper.boxes(opening)) {
    const Pose pose = gripper_in_table * box.pose;
    const Eigen::Vector3d half = 0.5 * box.size;
    const double reach = (pose.linear().row(2).cwiseAbs().transpose().array() * half.array()).sum();
    lowest = std::min(lowest, pose.translation().z() - reach);
  }
  return lowest;
}

}  // namespace

// ---- The graph ------------------------------------------------------------------------------

const ThetaPhiMap& RegraspGraph::map(int placement, int grasp) const {
  if (placement < 0 || placement >= static_cast<int>(placements_.size()) || grasp < 0 ||
      grasp >= static_cast<int>(grasps_.size())) {
    throw InputError("", "map",
                     "no placement " + std::to_string(placement) + " / grasp " +
                         std::to_string(grasp) + " in the regrasp graph");
  }
  return maps_[static_cast<size_t>(placement) * grasps_.size() + static_cast<size_t>(grasp)];
}

double RegraspGraph::thetaAt(int k) const { return -kPi + k * resolution_; }
double RegraspGraph::phiAt(int k) const { return k * resolution_; }

Pose RegraspGraph::partPose(int placement, int phi) const {
  return placementPose(placements_.at(static_cast<size_t>(placement)), phiAt(phi), spot_);
}

std::vector<std::pair<int, int>> RegraspGraph::vertices() const {
  std::vector<std::pair<int, int>> out;
  for (const ThetaPhiMap& m : maps_) {
    if (!m.empty()) out.emplace_back(m.placement, m.grasp);
  }
  return out;
}

std::vector<RegraspGraph::PlacementEdge> RegraspGraph::placementEdges() const {
  std::vector<PlacementEdge> out;
  const int np = static_cast<int>(placements_.size());
  const int ng = static_cast<int>(grasps_.size());
  for (int a = 0; a < np; ++a) {
    for (int b = a + 1; b < np; ++b) {
      for (int g = 0; g < ng; ++g) {
        if (!map(a, g).empty() && !map(b, g).empty()) {
          out.push_back({a, b, g});
          break;
        }
      }
    }
  }
  return out;
}

std::vector<RegraspGraph::GraspEdge> RegraspGraph::graspEdges() const {
  std::vector<GraspEdge> out;
  const int np = static_cast<int>(placements_.size());
  const int ng = static_cast<int>(grasps_.size());
  for (int a = 0; a < ng; ++a) {
    for (int b = a + 1; b < ng; ++b) {
      bool found = false;
      for (int p = 0; p < np && !found; ++p) {
        const ThetaPhiMap& ma = map(p, a);
        const ThetaPhiMap& mb = map(p, b);
        if (ma.empty() || mb.empty()) continue;
        for (int k = 0; k < n_phi_; ++k) {
          if (ma.phiValid(k) && mb.phiValid(k)) {
            out.push_back({a, b, p, k});
            found = true;
            break;
          }
        }
      }
    }
  }
  return out;
}

std::string regraspFingerprint(const Scene& scene, const std::string& part,
                               const CollisionWorld& world, const RegraspOptions& options) {
  const Body& body = regraspPart(scene, part);
  Digest d;
  d.add(std::string("handey-regrasp/1"));
  d.add(part);
  for (const Eigen::Vector3d& v : body.geometry->vertices()) d.add(v);
  for (const Eigen::Vector3i& t : body.geometry->triangles()) d.add(t.data(), 3 * sizeof(int));
  addToDigest(d, world.gripper().spec());
  const ArmModel& arm = world.arm();
  d.add(arm.source());
  for (int k = 0; k < arm.dof(); ++k) {
    d.add(arm.lowerLimits()[k]);
    d.add(arm.upperLimits()[k]);
  }
  d.add(scene.robot.base_pose);
  d.add(scene.robot.tool_link);
  d.add(scene.regrasp_area.min);
  d.add(scene.regrasp_area.max);
  for (const Body& b : scene.bodies()) {
    if (b.name == part || b.role == BodyRole::Clutter) continue;
    addToDigest(d, b);
  }
  d.add(options.resolution);
  d.add(options.lift);
  d.add(options.table_clearance);
  if (options.along_edge) d.add(std::string("along_edge"));
  return d.hex();
}

RegraspGraphPtr buildRegraspGraph(const Scene& scene, const std::string& part,
                                  const CollisionWorld& world, const IkSolver& ik,
                                  const RegraspOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const Body& body = regraspPart(scene, part);
  validateOptions(options, scene.source);
  const AxisBox& area = scene.regrasp_area;
  const Eigen::Vector3d size = area.size();
  if (!(size.x() > 0.0 && size.y() > 0.0 && size.z() > 0.0) || !size.allFinite()) {
    throw InputError(scene.source, "regrasp_area",
                     "the regrasp area is empty (size " + shortNumber(size.x(), 4) + " x " +
                         shortNumber(size.y(), 4) + " x " + shortNumber(size.z(), 4) +
                         "): there is nowhere to put the part down");
  }
  const std::string source = meshSource(scene, body);
  auto graph = std::make_shared<RegraspGraph>();
  graph->part_ = part;
  graph->fingerprint_ = regraspFingerprint(scene, part, world, options);
  graph->placements_ = computePlacements(*body.geometry, source);
  graph->resolution_ = options.resolution;
  graph->options_ = options;
  const int n = static_cast<int>(std::lround(kTwoPi / options.resolution));
  graph->n_theta_ = n;
  graph->n_phi_ = n;
  graph->spot_ = regraspSpot(area);

  // Grasps of the free part: the geometric candidates, each with the rotations at which the
  // gripper misses the part itself.
  GraspRequest request;
  request.part = body.geometry;
  request.part_name = part;
  request.gripper = world.gripper().spec();
  request.range_step = std::min(options.resolution, 2.0 * kPi / 180.0);
  request.centred = true;
  request.shallow = true;  // a low part lying flat is held by its shallow grasps
  request.along_edge = options.along_edge;
  for (Grasp& g : planGrasps(request).grasps) {
    if (g.valid && !g.range.empty()) graph->grasps_.push_back(std::move(g));
  }

  // Which placements fit in the area, at which phi.
  const Polyhedron hull = body.geometry->convexHull();
  graph->hull_vertices_ = hull.vertices();
  const Eigen::Vector3d lifted = graph->spot_ + Eigen::Vector3d(0.0, 0.0, options.lift);
  const int np = static_cast<int>(graph->placements_.size());
  const int ng = static_cast<int>(graph->grasps_.size());
  std::vector<std::vector<char>> fits(static_cast<size_t>(np), std::vector<char>(n, 0));
  graph->use_.resize(static_cast<size_t>(np));
  for (int i = 0; i < np; ++i) {
    const Placement& p = graph->placements_[static_cast<size_t>(i)];
    PlacementUse& use = graph->use_[static_cast<size_t>(i)];
    if (!p.stable) {
      use.reason = "unstable: the centre of mass falls " + shortNumber(-p.margin, 4) +
                   " m outside the face it would rest on";
      continue;
    }
    double height = 0.0;
    fits[static_cast<size_t>(i)] =
        fittingPhis(p, hull.vertices(), area, graph->spot_, n, options.lift, &height);
    use.fitting_phis = static_cast<int>(
        std::count(fits[static_cast<size_t>(i)].begin(), fits[static_cast<size_t>(i)].end(), 1));
    use.fits = use.fitting_phis > 0;
    if (!use.fits) {
      use.reason = height > size.z()
                       ? "does not fit in the regrasp area (height " + shortNumber(height, 4) +
                             " m > " + shortNumber(size.z(), 4) + " m)"
                       : "does not fit in the regrasp area at any phi";
    }
  }

  // The theta-phi maps.
  const Gripper& gripper = world.gripper();
  ArmTester tester(world, ik, part, &graph->stats_, true);
  graph->maps_.resize(static_cast<size_t>(np) * static_cast<size_t>(ng));
  for (int i = 0; i < np; ++i) {
    const Placement& p = graph->placements_[static_cast<size_t>(i)];
    for (int j = 0; j < ng; ++j) {
      const Grasp& grasp = graph->grasps_[static_cast<size_t>(j)];
      ThetaPhiMap& m = graph->maps_[static_cast<size_t>(i) * ng + static_cast<size_t>(j)];
      m.placement = i;
      m.grasp = j;
      m.n_theta = n;
      m.n_phi = n;
      m.cell.assign(static_cast<size_t>(n) * n, -1);
      m.best_theta.assign(static_cast<size_t>(n), -1);
      if (!graph->use_[static_cast<size_t>(i)].fits) continue;
      const double opening = holdingOpening(gripper, grasp);
      const Pose table_part = p.onTable(0.0);
      int branch = 0;
      for (int t = 0; t < n; ++t) {
        const double theta = graph->thetaAt(t);
        if (!inRange(grasp, theta)) continue;
        const Pose in_part = grasp.gripperPose(theta, gripper.spec());
        // With the part resting on the table the gripper must clear its top (the arm is
        // checked with the part lifted). Turning about the vertical keeps heights: a gripper
        // too low at phi = 0 is at every phi.
        if (lowestGripperPoint(gripper, table_part * in_part, opening) < options.table_clearance) {
          continue;
        }
        for (int k = 0; k < n; ++k) {
          if (!fits[static_cast<size_t>(i)][static_cast<size_t>(k)]) continue;
          ++graph->stats_.cells;
          const Pose part_world = placementPose(p, graph->phiAt(k), lifted);
          const std::optional<IkJoints> q =
              tester.holding(part_world * in_part, part_world, opening, &branch);
          if (!q) continue;
          m.cell[static_cast<size_t>(k) * n + static_cast<size_t>(t)] =
              static_cast<int>(m.configurations.size());
          m.configurations.push_back(*q);
        }
      }
      std::vector<char> row(static_cast<size_t>(n));
      for (int k = 0; k < n; ++k) {
        for (int t = 0; t < n; ++t) row[static_cast<size_t>(t)] = m.valid(k, t) ? 1 : 0;
        m.best_theta[static_cast<size_t>(k)] = middleOfLongestRun(row);
      }
      graph->stats_.valid_cells += m.validCount();
    }
  }
  graph->stats_.build_ms = msSince(t0);
  return graph;
}

bool RegraspGraph::anyPlacementFits() const {
  return std::any_of(use_.begin(), use_.end(), [](const PlacementUse& u) { return u.fits; });
}

// ---- Cache ----------------------------------------------------------------------------------

RegraspGraphPtr RegraspCache::get(const Scene& scene, const std::string& part,
                                  const CollisionWorld& world, const IkSolver& ik,
                                  const RegraspOptions& options) {
  const std::string key = regraspFingerprint(scene, part, world, options);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = graphs_.find(key);
    if (it != graphs_.end()) return it->second;
  }
  RegraspGraphPtr graph = buildRegraspGraph(scene, part, world, ik, options);
  std::lock_guard<std::mutex> lock(mutex_);
  const auto [it, fresh] = graphs_.emplace(key, std::move(graph));
  if (fresh) ++builds_;
  return it->second;
}

int RegraspCache::builds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return builds_;
}

int RegraspCache::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(graphs_.size());
}

void RegraspCache::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  graphs_.clear();
}

// ---- Search ---------------------------------------------------------------------------------

const char* toString(RegraspPlan::Status status) {
  switch (status) {
    case RegraspPlan::Status::Direct:
      return "direct";
    case RegraspPlan::Status::Found:
      return "found";
    case RegraspPlan::Status::Impossible:
      return "impossible";
  }
  return "?";
}

namespace {

// Every (grasp, theta sample) at which the arm holds the part at `part_world` with nothing
// in collision, with the configuration; resting: the gripper also stays resting_clearance
// above the part's lowest point.
std::vector<GraspChoice> graspsAt(const RegraspGraph& graph, const CollisionWorld& world,
                                  const IkSolver& ik, const Pose& part_world,
                                  std::optional<double> resting_clearance) {
  const Gripper& gripper = world.gripper();
  double floor = -std::numeric_limits<double>::infinity();
  if (resting_clearance) {
    floor = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& v : graph.hullVertices())
      floor = std::min(floor, (part_world * v).z());
    floor += *resting_clearance;
  }
  ArmTester tester(world, ik, graph.part(), nullptr, false);
  std::vector<GraspChoice> out;
  for (size_t j = 0; j < graph.grasps().size(); ++j) {
    const Grasp& grasp = graph.grasps()[j];
    const double opening = holdingOpening(gripper, grasp);
    for (int t = 0; t < graph.thetaCount(); ++t) {
      const double theta = graph.thetaAt(t);
      if (!inRange(grasp, theta)) continue;
      const Pose g = part_world * grasp.gripperPose(theta, gripper.spec());
      if (lowestGripperPoint(gripper, g, opening) < floor) continue;
      if (const std::optional<IkJoints> q = tester.reaching(g, opening)) {
        out.push_back(GraspChoice{static_cast<int>(j), theta, *q});
      }
    }
  }
  return out;
}

}  // namespace

std::vector<GraspChoice> regraspChoicesAt(const RegraspGraph& graph, const CollisionWorld& world,
                                          const IkSolver& ik, const Pose& part_world,
                                          std::optional<double> resting_clearance) {
  return graspsAt(graph, world, ik, part_world, resting_clearance);
}

namespace {

std::string graspList(const std::vector<int>& grasps, const RegraspGraph& graph) {
  std::ostringstream out;
  for (size_t k = 0; k < grasps.size(); ++k) {
    const Grasp& g = graph.grasps()[static_cast<size_t>(grasps[k])];
    out << (k ? ", " : "") << grasps[k] << " (faces " << g.face << "/" << g.opposite_face << ")";
  }
  return out.str();
}

}  // namespace

std::optional<std::pair<int, double>> matchGrasp(const RegraspGraph& graph,
                                                 const GripperSpec& gripper,
                                                 const Pose& gripper_in_part) {
  constexpr double kDistance = 0.002;
  const double angle = 2.0 * kPi / 180.0;
  const Eigen::Vector3d z = gripper_in_part.linear().col(2);
  std::optional<std::pair<int, double>> best;
  double best_error = std::numeric_limits<double>::infinity();
  for (size_t j = 0; j < graph.grasps().size(); ++j) {
    const Grasp& g = graph.grasps()[j];
    // The rotation about the axis that brings the approach nearest to the gripper's z.
    const double theta = std::atan2(z.dot(g.axis.cross(g.approach)), z.dot(g.approach));
    const Pose pose = g.gripperPose(theta, gripper);
    const double d = (pose.translation() - gripper_in_part.translation()).norm();
    const double r = rotationDistance(pose, gripper_in_part);
    if (d <= kDistance && r <= angle && d / kDistance + r / angle < best_error) {
      best_error = d / kDistance + r / angle;
      best = std::make_pair(static_cast<int>(j), theta);
    }
  }
  return best;
}

RegraspPlan planRegrasp(const RegraspGraph& graph, const CollisionWorld& world, const IkSolver& ik,
                        const RegraspQuery& query) {
  const auto t0 = std::chrono::steady_clock::now();
  if (query.start_pose.has_value() == query.in_hand.has_value()) {
    throw InputError("", "start", "give either the part's resting pose or the grasp in hand");
  }
  if (!isFinite(query.goal_pose) || (query.start_pose && !isFinite(*query.start_pose))) {
    throw InputError("", "pose", "the part's start or goal pose is not finite");
  }
  const int ng = static_cast<int>(graph.grasps().size());
  const int np = static_cast<int>(graph.placements().size());
  const int nphi = graph.phiCount();
  const int nt = graph.thetaCount();
  RegraspPlan plan;
  const auto stopped = [&](const char* before) {
    plan.stage.finish(query.stop.status(), std::string("stopped before ") + before);
    plan.stage.timing.total_ms = msSince(t0);
    return plan;
  };
  if (query.stop.stopNow()) return stopped("the start and final grasps");
  // A hand state: grasp j held at theta sample t, numbered j * nt + t. Held, theta cannot
  // change: a put-down is at the theta the part was picked up with.
  const auto thetaSample = [&](double theta) {
    const double turns = (theta + kPi) / graph.resolution();
    return static_cast<int>(std::lround(turns)) % nt;
  };
  std::vector<std::optional<GraspChoice>> start(static_cast<size_t>(ng) * nt);
  bool start_has_q = true;
  if (query.in_hand) {
    const auto [index, theta] = *query.in_hand;
    if (index < 0 || index >= ng || !std::isfinite(theta)) {
      throw InputError("", "in_hand",
                       "grasp " + std::to_string(index) + " is not one of the part's " +
                           std::to_string(ng) + " grasps");
    }
    // The nearest theta sample stands for the grasp in hand.
    const int t = (thetaSample(theta) + nt) % nt;
    start[static_cast<size_t>(index * nt + t)] =
        GraspChoice{index, graph.thetaAt(t), IkJoints::Zero()};
    start_has_q = false;
  } else {
    const std::vector<GraspChoice> computed =
        query.start_choices != nullptr
            ? std::vector<GraspChoice>{}
            : graspsAt(graph, world, ik, *query.start_pose, query.start_clearance);
    for (const GraspChoice& c : query.start_choices ? *query.start_choices : computed) {
      start[static_cast<size_t>(c.grasp * nt + thetaSample(c.theta))] = c;
    }
    for (int j : query.excluded_start_grasps) {
      if (j < 0 || j >= ng) continue;
      for (int t = 0; t < nt; ++t) start[static_cast<size_t>(j * nt + t)].reset();
    }
  }
  const auto handIndex = [&](const RegraspQuery::Hand& h) {
    if (h.grasp < 0 || h.grasp >= ng || !std::isfinite(h.theta)) return -1;
    return h.grasp * nt + (thetaSample(h.theta) + nt) % nt;
  };
  for (const RegraspQuery::Hand& h : query.excluded_start_hands) {
    if (handIndex(h) >= 0) start[static_cast<size_t>(handIndex(h))].reset();
  }
  std::vector<std::optional<GraspChoice>> at_goal(static_cast<size_t>(ng) * nt);
  {
    const std::vector<GraspChoice> computed =
        query.goal_choices != nullptr ? std::vector<GraspChoice>{}
                                      : graspsAt(graph, world, ik, query.goal_pose, std::nullopt);
    for (const GraspChoice& c : query.goal_choices ? *query.goal_choices : computed) {
      at_goal[static_cast<size_t>(c.grasp * nt + thetaSample(c.theta))] = c;
    }
  }
  for (const RegraspQuery::Hand& h : query.excluded_goal_hands) {
    if (handIndex(h) >= 0) at_goal[static_cast<size_t>(handIndex(h))].reset();
  }
  for (int j = 0; j < ng; ++j) {
    bool s = false, f = false;
    for (int t = 0; t < nt; ++t) {
      s = s || start[static_cast<size_t>(j * nt + t)].has_value();
      f = f || at_goal[static_cast<size_t>(j * nt + t)].has_value();
    }
    if (s) plan.start_grasps.push_back(j);
    if (f) plan.final_grasps.push_back(j);
  }
  plan.stage.timing.add("grasps", msSince(t0));
  if (query.stop.stopNow()) return stopped("the search");
  const auto t_search = std::chrono::steady_clock::now();
  const auto finish = [&]() {
    plan.stage.timing.add("search", msSince(t_search));
    plan.stage.timing.total_ms = msSince(t0);
    plan.stage.status =
        plan.status == RegraspPlan::Status::Impossible ? StageStatus::NoSolution : StageStatus::Ok;
    return plan;
  };
  if (plan.start_grasps.empty()) {
    plan.stage.reason = "no grasp picks the part up where it is (of " + std::to_string(ng) +
                        " grasps, none has a collision-free arm configuration)";
    return finish();
  }
  if (plan.final_grasps.empty()) {
    plan.stage.reason =
        "no grasp holds the part at its goal with a collision-free arm: the assembly "
        "blocks all " +
        std::to_string(ng) + " grasps";
    return finish();
  }
  const int hands = ng * nt;
  // Direct: one hand state that picks the part up and assembles it.
  {
    double best = std::numeric_limits<double>::infinity();
    for (int h = 0; h < hands; ++h) {
      if (!start[static_cast<size_t>(h)] || !at_goal[static_cast<size_t>(h)]) continue;
      const double d = start_has_q ? jointDistance(start[static_cast<size_t>(h)]->q,
                                                   at_goal[static_cast<size_t>(h)]->q)
                                   : 0.0;
      if (d < best) {
        best = d;
        plan.status = RegraspPlan::Status::Direct;
        plan.start = *start[static_cast<size_t>(h)];
        plan.goal = *at_goal[static_cast<size_t>(h)];
        plan.joint_motion = d;
      }
    }
    if (plan.status == RegraspPlan::Status::Direct) return finish();
  }

  // Where the part may rest: bucket (placement i, phi k) lists the hand states valid there;
  // and for each hand state, the buckets.
  const int buckets = np * nphi;
  const auto phiSample = [&](double phi) {
    const double turns = std::fmod(phi, kTwoPi) / graph.resolution();
    return ((static_cast<int>(std::lround(turns)) % nphi) + nphi) % nphi;
  };
  std::set<std::pair<int, int>> excluded_rests;  // (bucket, hand state)
  for (const RegraspQuery::Rest& r : query.excluded_rests) {
    if (r.placement < 0 || r.placement >= np || !std::isfinite(r.phi) || handIndex(r.hand) < 0)
      continue;
    excluded_rests.emplace(r.placement * nphi + phiSample(r.phi), handIndex(r.hand));
  }
  std::vector<std::vector<int>> members(static_cast<size_t>(buckets));
  std::vector<std::vector<int>> where(static_cast<size_t>(hands));
  for (int i = 0; i < np; ++i) {
    for (int j = 0; j < ng; ++j) {
      const ThetaPhiMap& m = graph.map(i, j);
      if (m.empty()) continue;
      for (int k = 0; k < nphi; ++k) {
        for (int t = 0; t < nt; ++t) {
          if (!m.valid(k, t)) continue;
          if (!excluded_rests.empty() && excluded_rests.count({i * nphi + k, j * nt + t})) continue;
          members[static_cast<size_t>(i * nphi + k)].push_back(j * nt + t);
          where[static_cast<size_t>(j * nt + t)].push_back(i * nphi + k);
        }
      }
    }
  }
  const auto configAt = [&](int bucket, int hand) -> const IkJoints& {
    return graph.map(bucket / nphi, hand / nt).at(bucket % nphi, hand % nt);
  };
  // Regrasps still needed from each hand state to one that assembles (breadth first; a
  // regrasp joins two hand states valid in one bucket).
  constexpr int kFar = std::numeric_limits<int>::max();
  std::vector<int> to_final(static_cast<size_t>(hands), kFar);
  std::vector<int> frontier;
  for (int h = 0; h < hands; ++h) {
    if (at_goal[static_cast<size_t>(h)]) {
      to_final[static_cast<size_t>(h)] = 0;
      frontier.push_back(h);
    }
  }
  std::vector<char> bucket_done(static_cast<size_t>(buckets), 0);
  for (int r = 1; !frontier.empty(); ++r) {
    std::vector<int> next;
    for (int h : frontier) {
      for (int b : where[static_cast<size_t>(h)]) {
        if (bucket_done[static_cast<size_t>(b)]) continue;
        bucket_done[static_cast<size_t>(b)] = 1;
        for (int other : members[static_cast<size_t>(b)]) {
          if (to_final[static_cast<size_t>(other)] == kFar) {
            to_final[static_cast<size_t>(other)] = r;
            next.push_back(other);
          }
        }
      }
    }
    frontier = std::move(next);
  }
  int regrasps = kFar;
  for (int h = 0; h < hands; ++h) {
    if (start[static_cast<size_t>(h)])
      regrasps = std::min(regrasps, to_final[static_cast<size_t>(h)]);
  }
  if (regrasps == kFar) {
    int usable = 0;
    for (const PlacementUse& u : graph.placementUse()) usable += u.fits ? 1 : 0;
    plan.stage.reason = "the grasps that pick the part up (" + graspList(plan.start_grasps, graph) +
                        ") and those that permit the assembly (" +
                        graspList(plan.final_grasps, graph) +
                        ") are joined by no sequence of put-downs and pick-ups on the " +
                        std::to_string(usable) + " placements that fit in the regrasp area";
    return finish();
  }

  // The least arm motion among sequences of `regrasps` regrasps, layer by layer: a state holds
  // hand h at configuration q (where it was picked up), one per hand state and layer, the
  // cheapest; into each bucket the cheapest put-down is carried on to the pick-ups there.
  struct State {
    int hand = -1;
    IkJoints q = IkJoints::Zero();
    bool has_q = true;
    double cost = 0.0;
    int parent = -1;    // state index in the previous layer
    int bucket = -1;    // where it was picked up (-1 at the start)
    int put_hand = -1;  // the hand state it was put down with
  };
  std::vector<std::vector<State>> layers(1);
  for (int h = 0; h < hands; ++h) {
    if (!start[static_cast<size_t>(h)] || to_final[static_cast<size_t>(h)] != regrasps) continue;
    State s;
    s.hand = h;
    s.q = start[static_cast<size_t>(h)]->q;
    s.has_q = start_has_q;
    layers[0].push_back(s);
  }
  for (int r = 1; r <= regrasps; ++r) {
    const std::vector<State>& previous = layers.back();
    std::vector<double> put_cost(static_cast<size_t>(buckets),
                                 std::numeric_limits<double>::infinity());
    std::vector<int> put_from(static_cast<size_t>(buckets), -1);
    for (size_t si = 0; si < previous.size(); ++si) {
      const State& s = previous[si];
      for (int b : where[static_cast<size_t>(s.hand)]) {
        const double c = s.cost + (s.has_q ? jointDistance(s.q, configAt(b, s.hand)) : 0.0);
        if (c < put_cost[static_cast<size_t>(b)]) {
          put_cost[static_cast<size_t>(b)] = c;
          put_from[static_cast<size_t>(b)] = static_cast<int>(si);
        }
      }
    }
    std::vector<State> next;
    std::vector<int> slot(static_cast<size_t>(hands), -1);
    for (int b = 0; b < buckets; ++b) {
      if (put_from[static_cast<size_t>(b)] < 0) continue;
      const State& from = previous[static_cast<size_t>(put_from[static_cast<size_t>(b)])];
      const IkJoints& q_put = configAt(b, from.hand);
      for (int h : members[static_cast<size_t>(b)]) {
        if (h == from.hand || to_final[static_cast<size_t>(h)] != regrasps - r) continue;
        const IkJoints& q_pick = configAt(b, h);
        const double c = put_cost[static_cast<size_t>(b)] + jointDistance(q_put, q_pick);
        int& at = slot[static_cast<size_t>(h)];
        if (at >= 0 && next[static_cast<size_t>(at)].cost <= c) continue;
        State s;
        s.hand = h;
        s.q = q_pick;
        s.cost = c;
        s.parent = put_from[static_cast<size_t>(b)];
        s.bucket = b;
        s.put_hand = from.hand;
        if (at < 0) {
          at = static_cast<int>(next.size());
          next.push_back(s);
        } else {
          next[static_cast<size_t>(at)] = s;
        }
      }
    }
    layers.push_back(std::move(next));
  }
  int best = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  const std::vector<State>& last = layers.back();
  for (size_t si = 0; si < last.size(); ++si) {
    const State& s = last[si];
    if (!at_goal[static_cast<size_t>(s.hand)]) continue;
    const double c = s.cost + jointDistance(s.q, at_goal[static_cast<size_t>(s.hand)]->q);
    if (c < best_cost) {
      best_cost = c;
      best = static_cast<int>(si);
    }
  }
  if (best < 0) {
    // The greedy carry-over lost every sequence the distances promise (cannot happen while
    // each bucket passes its cheapest put-down on to all its pick-ups).
    plan.stage.reason = "internal: no sequence of " + std::to_string(regrasps) + " regrasps";
    return finish();
  }
  plan.status = RegraspPlan::Status::Found;
  plan.joint_motion = best_cost;
  plan.goal = *at_goal[static_cast<size_t>(last[static_cast<size_t>(best)].hand)];
  plan.steps.resize(static_cast<size_t>(regrasps));
  int at = best;
  for (int r = regrasps; r >= 1; --r) {
    const State& s = layers[static_cast<size_t>(r)][static_cast<size_t>(at)];
    RegraspStep& step = plan.steps[static_cast<size_t>(r - 1)];
    const int i = s.bucket / nphi, k = s.bucket % nphi;
    step.placement = i;
    step.phi = graph.phiAt(k);
    step.part_world = graph.partPose(i, k);
    step.put_down = GraspChoice{s.put_hand / nt, graph.thetaAt(s.put_hand % nt),
                                configAt(s.bucket, s.put_hand)};
    step.pick_up = GraspChoice{s.hand / nt, graph.thetaAt(s.hand % nt), s.q};
    at = s.parent;
  }
  const State& first = layers[0][static_cast<size_t>(at)];
  plan.start = start_has_q
                   ? *start[static_cast<size_t>(first.hand)]
                   : GraspChoice{first.hand / nt, graph.thetaAt(first.hand % nt), IkJoints::Zero()};
  return finish();
}

}  // namespace handey
