#include "core/planning/three_plus_three.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <queue>
#include <random>
#include <string>
#include <vector>

#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/geometry/obb.hpp"
#include "core/planning/grid_search.hpp"

namespace handey {
namespace {

// The 3-D space is that of joints 1-3; links()[3] carries the wrist box.
constexpr int kBase = 3;
constexpr int kBoxLink = 3;

using Clock = std::chrono::steady_clock;

std::string pairText(const std::pair<std::string, std::string>& pair) {
  return pair.first + " / " + pair.second;
}

std::string firstPair(const CollisionReport& report) {
  return report.pairs.empty() ? std::string("?") : pairText(report.pairs.front());
}

// ---- the wrist box ------------------------------------------------------------------------

// The wrist box along a wrist route (wrist joint vectors, straight between them), joints 1-3
// taken from `q_template` (they do not matter in link 3's frame).
WristBox boxAlongRoute(const CollisionWorld& world, const Eigen::VectorXd& q_template,
                       const std::vector<Eigen::VectorXd>& route, double opening,
                       const std::optional<HeldPart>& held, const ThreePlusThreeOptions& options) {
  const int dof = world.arm().dof();
  const double pad_target = std::max(options.wrist_box_padding, 1e-4);
  // Between two samples no point moves (relative to link 3) more than the displacement bound
  // of the wrist joints' step, so every configuration between is within half of it of one.
  const Eigen::VectorXd lever = world.leverArms(held);
  WristBox out;
  thread_local std::vector<Eigen::Vector3d> corners;
  corners.clear();
  Eigen::VectorXd q = q_template;
  for (size_t piece = 0; piece + 1 < route.size(); ++piece) {
    const Eigen::VectorXd& a = route[piece];
    const Eigen::VectorXd& b = route[piece + 1];
    double travel = 0.0;
    for (int j = kBase; j < dof; ++j) travel += lever[j] * std::abs(b[j - kBase] - a[j - kBase]);
    const int intervals =
        static_cast<int>(std::clamp(std::ceil(travel / (2.0 * pad_target)), 1.0, 4000.0));
    out.samples += intervals + (piece == 0 ? 1 : 0);
    out.padding = std::max(out.padding, 0.5 * travel / intervals);
    for (int k = piece == 0 ? 0 : 1; k <= intervals; ++k) {
      const double t = static_cast<double>(k) / intervals;
      q.tail(dof - kBase) = a + t * (b - a);
      world.distalCorners(q, kBoxLink, opening, held, corners);
    }
  }
  // The box aligned with link 3's frame, or along the principal axes when that is smaller.
  const Obb fitted = fitObb(corners);
  const Eigen::Matrix3d& axes = fitted.rotation;
  const Eigen::Vector3d& centre = fitted.center;
  const Eigen::Vector3d size = 2.0 * fitted.half;
  const double grow = out.padding + std::max(0.0, options.wrist_box_margin);
  out.box.name = "wrist_box";
  out.box.link = kBoxLink;
  out.box.pose = Pose::Identity();
  out.box.pose.linear() = axes;
  out.box.pose.translation() = centre;
  out.box.size = (size.array() + 2.0 * grow).max(1e-6);
  out.box.stands_for = world.distalObjects(kBoxLink, held);
  return out;
}

// One planning query.
class Planner {
 public:
  Planner(const CollisionWorld& world, const MotionRequest& request,
          const ThreePlusThreeOptions& options)
      : world_(world), request_(request), options_(options), t0_(Clock::now()) {}

  MotionResult run();

 private:
  const CollisionWorld& world_;
  const MotionRequest& request_;
  const ThreePlusThreeOptions& options_;
  Clock::time_point t0_;
  MotionResult result_;
  int dof_ = 0;

  SegmentQuery full_query_;
  SegmentQuery edge_query_;
  SegmentQuery box_query_;  // the approximate arm at the request's resolution (shortcuts)
  CollisionQuery cell_query_;
  ProxyArmPtr proxy_;
  WristBox box_;
  std::string box_text_;

  // Grid over the joint-limit box of joints 1-3.
  Eigen::Vector3d lower_, step_;
  std::array<int, 3> cells_{0, 0, 0};
  GridCellTable table_;
  std::array<double, 26> direction_cost_{};  // joint-space length of a step in each direction
  Eigen::VectorXd q_cell_;                   // scratch: a cell centre with the start's wrist
  Eigen::VectorXd q_edge_a_, q_edge_b_;      // scratch: an edge's ends

  // Counters.
  long cells_evaluated_ = 0, edges_checked_ = 0, edges_blocked_ = 0, proxy_samples_ = 0;
  long fixed_cells_ = 0, fixed_expansions_ = 0;
  long full_segments_ = 0, full_samples_ = 0, expansions_ = 0, proxy_shortcut_checks_ = 0,
       proxy_shortcuts_free_ = 0;
  int shortcuts_ = 0, searches_ = 0;
  // Milliseconds spent per phase.
  double ms_direct_ = 0, ms_box_ = 0, ms_free_ = 0, ms_search_ = 0, ms_shortcut_ = 0, ms_final_ = 0;
  bool grid_used_ = false, timed_out_ = false;

  bool overTime() {
    if (msSince(t0_) > 1000.0 * request_.time_limit_s || request_.stop.stopNow()) timed_out_ = true;
    return timed_out_;
  }
  MotionResult finish(MotionStatus status, std::string reason = {});
  SegmentReport fullSegment(const Eigen::VectorXd& a, const Eigen::VectorXd& b, bool check_ends);
  // True when the segment is free for the whole arm: by the approximate arm when both ends'
  // wrists lie on the wrist interpolation (then every wrist value between does, and the box
  // encloses them), else, or when the approximate arm collides, by the full model.
  bool segmentFree(const Eigen::VectorXd& a, const Eigen::VectorXd& b, bool check_ends);
  // The wrist route: wrist joint vectors from the start's to the goal's, straight between
  // them (the straight interpolation, or a route round a self-collision of the wrist), and
  // their cumulative joint-space lengths.
  std::vector<Eigen::VectorXd> route_;
  std::vector<double> route_length_;
  bool planWristRoute(std::string& why);
  Eigen::VectorXd wristAt(double fraction) const;
  // True when both ends' wrists lie on one piece of the route: the segment's wrists then stay
  // on it, inside the box and clear of the wrist's own collisions.
  bool onOneRoutePiece(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const;
  long wrist_cells_ = 0;

  Eigen::Vector3d centre(const GridCell& c) const {
    return lower_ + step_.cwiseProduct(Eigen::Vector3d(c.i[0] + 0.5, c.i[1] + 0.5, c.i[2] + 0.5));
  }
  GridCell cellContaining(const Eigen::Vector3d& q) const {
    GridCell c;
    for (int j = 0; j < 3; ++j) {
      c.i[j] =
          std::clamp(static_cast<int>(std::floor((q[j] - lower_[j]) / step_[j])), 0, cells_[j] - 1);
    }
    return c;
  }
  Eigen::VectorXd full(const Eigen::Vector3d& base, const Eigen::VectorXd& wrist_from) const {
    Eigen::VectorXd q = wrist_from;
    q.head<3>() = base;
    return q;
  }

  void buildGrid();
  bool cellFree(GridNode& node);
  bool edgeFree(std::uint64_t a, std::uint64_t b);
  // Free point near `end` (joints 1-3 of it) reachable from it with its wrist fixed.
  bool freePoint(const Eigen::VectorXd& end, const char* side, std::uint64_t& found,
                 std::string& why);
  // The paper's connection: a search in the 3-D space of joints 1-3 for the full arm with the
  // wrist fixed at the end's values, from `end` to the first cell free for the wrist box.
  // `chain` gets joints 1-3 of the waypoints from the end outwards, the last one the centre
  // of `free_cell`.
  bool fixedWristSearch(const Eigen::VectorXd& end, const Eigen::VectorXd& other,
                        std::vector<Eigen::Vector3d>& chain, std::uint64_t& free_cell,
                        std::string& why);
  // Free point and the connection to it: straight when freePoint finds one, else searched.
  bool connect(const Eigen::VectorXd& end, const Eigen::VectorXd& other, const char* side,
               std::vector<Eigen::Vector3d>& chain, std::uint64_t& free_cell, std::string& why);
  // A* over the free cells, edges assumed free unless known blocked.
  enum class Outcome { Found, Exhausted, Budget, Time };
  Outcome astar(std::uint64_t from, std::uint64_t to, std::vector<std::uint64_t>& cells,
                long max_expansions = -1);
  // A* from each end in turn with growing budgets, so that an end shut in a small region of
  // the approximate arm's free space is found out by exhausting that region quickly.
  Outcome bothWays(std::uint64_t from, std::uint64_t to, std::vector<std::uint64_t>& cells);
  Outcome search_outcome_ = Outcome::Found;
  // Lazy search: A* assuming unchecked edges free, then the edges of its path checked in
  // order; a blocked edge is remembered and bypassed, until the path has only free edges.
  bool search(std::uint64_t from, std::uint64_t to, std::vector<std::uint64_t>& cells);
  void shortcut(std::vector<Eigen::VectorXd>& path, std::vector<char>& verified);
};

MotionResult Planner::finish(MotionStatus status, std::string reason) {
  result_.status = status;
  const StageStatus stopped = request_.stop.status();
  result_.stage.finish(status == MotionStatus::Solved ? StageStatus::Ok
                       : stopped != StageStatus::Ok   ? stopped
                                                      : StageStatus::NoSolution,
                       std::move(reason));
  if (status != MotionStatus::Solved) result_.path.clear();
  result_.stage.timing.total_ms = msSince(t0_);
  auto stat = [&](const char* name, double value) { result_.stats.emplace_back(name, value); };
  stat("grid_used", grid_used_ ? 1.0 : 0.0);
  stat("cells_evaluated", static_cast<double>(cells_evaluated_));
  stat("cells_touched", static_cast<double>(table_.size()));
  stat("expansions", static_cast<double>(expansions_));
  stat("wrist_route_pieces", route_.empty() ? 0.0 : static_cast<double>(route_.size() - 1));
  stat("wrist_route_cells", static_cast<double>(wrist_cells_));
  stat("fixed_wrist_cells", static_cast<double>(fixed_cells_));
  stat("fixed_wrist_expansions", static_cast<double>(fixed_expansions_));
  stat("edges_checked", static_cast<double>(edges_checked_));
  stat("edges_blocked", static_cast<double>(edges_blocked_));
  stat("searches", searches_);
  stat("proxy_samples", static_cast<double>(proxy_samples_));
  stat("full_segments", static_cast<double>(full_segments_));
  stat("full_samples", static_cast<double>(full_samples_));
  stat("shortcuts", shortcuts_);
  stat("shortcut_checks_by_box", static_cast<double>(proxy_shortcut_checks_));
  stat("shortcuts_certified_by_box", static_cast<double>(proxy_shortcuts_free_));
  if (proxy_) {
    stat("box_x", box_.box.size.x());
    stat("box_y", box_.box.size.y());
    stat("box_z", box_.box.size.z());
    stat("box_samples", box_.samples);
    stat("grid_x", cells_[0]);
    stat("grid_y", cells_[1]);
    stat("grid_z", cells_[2]);
  }
  stat("waypoints", static_cast<double>(result_.path.size()));
  stat("ms_direct", ms_direct_);
  stat("ms_box", ms_box_);
  stat("ms_free_points", ms_free_);
  stat("ms_search", ms_search_);
  stat("ms_shortcut", ms_shortcut_);
  stat("ms_final_check", ms_final_);
  return std::move(result_);
}

SegmentReport Planner::fullSegment(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                                   bool check_ends) {
  full_query_.check_endpoints = check_ends;
  SegmentReport report = world_.checkSegment(a, b, request_.opening, request_.held, full_query_);
  ++full_segments_;
  full_samples_ += report.checked;
  return report;
}

bool Planner::onOneRoutePiece(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  auto onPiece = [&](const Eigen::VectorXd& q, size_t k) {
    const Eigen::VectorXd delta = route_[k + 1] - route_[k];
    const Eigen::VectorXd w = q.tail(dof_ - kBase) - route_[k];
    const double length2 = delta.squaredNorm();
    const double f = length2 > 0.0 ? std::clamp(w.dot(delta) / length2, 0.0, 1.0) : 0.0;
    return (w - f * delta).norm() <= 1e-9;
  };
  for (size_t k = 0; k + 1 < route_.size(); ++k) {
    if (onPiece(a, k) && onPiece(b, k)) return true;
  }
  return false;
}

Eigen::VectorXd Planner::wristAt(double fraction) const {
  const double total = route_length_.back();
  if (total <= 0.0) return route_.back();
  const double s = std::clamp(fraction, 0.0, 1.0) * total;
  size_t k = 0;
  while (k + 2 < route_.size() && route_length_[k + 1] < s) ++k;
  const double piece = route_length_[k + 1] - route_length_[k];
  const double t = piece > 0.0 ? std::clamp((s - route_length_[k]) / piece, 0.0, 1.0) : 0.0;
  return route_[k] + t * (route_[k + 1] - route_[k]);
}

bool Planner::planWristRoute(std::string& why) {
  // The pairs among link 3, the wrist links, the hand and the held part depend on the wrist
  // joints only: checked along the route, they hold at every point of the plan.
  const int nw = dof_ - kBase;
  const Eigen::VectorXd w_s = request_.start.tail(nw), w_g = request_.goal.tail(nw);
  SegmentQuery self = full_query_;
  self.check_endpoints = true;
  Eigen::VectorXd qa = request_.start, qb = request_.start;
  auto wristFree = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b, bool ends,
                       SegmentReport* out) {
    qa.tail(nw) = a;
    qb.tail(nw) = b;
    self.check_endpoints = ends;
    SegmentReport r =
        world_.checkDistalSelfSegment(qa, qb, kBoxLink, request_.opening, request_.held, self);
    ++full_segments_;
    full_samples_ += r.checked;
    if (out) *out = r;
    return !r.collision;
  };
  auto finishRoute = [&]() {
    route_length_.assign(1, 0.0);
    for (size_t k = 1; k < route_.size(); ++k) {
      route_length_.push_back(route_length_.back() + (route_[k] - route_[k - 1]).norm());
    }
  };
  SegmentReport straight;
  if (wristFree(w_s, w_g, true, &straight)) {
    route_ = {w_s, w_g};
    finishRoute();
    return true;
  }
  why = "the wrist motion from its start to its goal values collides with the arm itself: " +
        firstPair(straight.report) + " at " + fixed(100.0 * straight.t, 0) +
        " % of the wrist motion";
  if (nw != 3 || options_.wrist_route_cells <= 0) return false;

  // A route round it: lazy-free A* (points and edges checked when popped) over a grid of
  // the wrist joints' limits, the ends joined to the points around them.
  const ArmModel& arm = world_.arm();
  const Eigen::VectorXd lever = world_.leverArms(request_.held);
  Eigen::Vector3d lower, step;
  std::array<int, 3> n{};
  for (int j = 0; j < 3; ++j) {
    const Joint& joint = arm.joints()[kBase + j];
    const double range = joint.upper - joint.lower;
    const double h = std::clamp(options_.cell_displacement / std::max(lever[kBase + j], 1e-6),
                                range / 2e6, range);
    n[j] = std::max(1, static_cast<int>(std::ceil(range / h)));
    lower[j] = joint.lower;
    step[j] = range / n[j];
  }
  auto centreOf = [&](const GridCell& c) -> Eigen::VectorXd {
    return lower + step.cwiseProduct(Eigen::Vector3d(c.i[0] + 0.5, c.i[1] + 0.5, c.i[2] + 0.5));
  };
  auto around = [&](const Eigen::VectorXd& w) {
    GridCell c;
    for (int j = 0; j < 3; ++j) {
      c.i[j] = std::clamp(static_cast<int>(std::floor((w[j] - lower[j]) / step[j])), 0, n[j] - 1);
    }
    return c;
  };
  GridCellTable table;
  GridOpenList open;
  const Eigen::Vector3d goal3 = w_g;
  const double weight = std::max(1.0, options_.heuristic_weight);
  const GridCell home = around(w_s), away = around(w_g);
  for (int d = -1; d < 26; ++d) {
    const GridCell c = d >= 0 ? gridNeighbour(home, d) : home;
    if (!insideGrid(c, n)) continue;
    const double g = (centreOf(c) - w_s).norm();
    open.push({g + weight * (centreOf(c) - goal3).norm(), g, gridKey(c), kNoGridParent});
  }
  long budget = options_.wrist_route_cells;
  bool out_of_time = false;
  auto stop = [&] {
    if (budget <= 0) return true;
    out_of_time = (wrist_cells_ & 15) == 0 && overTime();
    return out_of_time;
  };
  auto settle = [&](const GridEntry& e, GridNode& node) {
    const Eigen::VectorXd w = centreOf(gridCell(e.key));
    if (node.state == 0) {
      --budget;
      ++wrist_cells_;
      node.state = wristFree(w, w, true, nullptr) ? 1 : 2;
    }
    if (node.state == 2) return false;
    const Eigen::VectorXd from = e.parent == kNoGridParent ? w_s : centreOf(gridCell(e.parent));
    return wristFree(from, w, false, nullptr);
  };
  auto isGoal = [&](const GridEntry& e) {
    // Near the goal's own cell, try to join the goal.
    const GridCell c = gridCell(e.key);
    return std::abs(c.i[0] - away.i[0]) <= 1 && std::abs(c.i[1] - away.i[1]) <= 1 &&
           std::abs(c.i[2] - away.i[2]) <= 1 && wristFree(centreOf(c), w_g, false, nullptr);
  };
  auto stepTo = [&](const GridCell& c, int, const GridCell& m, double g_from,
                    double best) -> std::optional<GridStep> {
    const double g = g_from + (centreOf(m) - centreOf(c)).norm();
    if (g > best + 2.0 * step.maxCoeff()) return std::nullopt;
    return GridStep{g, g + weight * (centreOf(m) - goal3).norm()};
  };
  const GridSearchResult found = gridSearch(table, open, n, stop, settle, isGoal, stepTo);
  if (out_of_time) return false;
  if (found.end == GridSearchEnd::Goal) {
    std::vector<Eigen::VectorXd> points{w_s};
    for (std::uint64_t k : gridPathTo(table, found.goal)) points.push_back(centreOf(gridCell(k)));
    points.push_back(w_g);
    // Greedy shortcut: from each point, the farthest later one joined without collision.
    route_ = {points.front()};
    size_t i = 0;
    while (i + 1 < points.size()) {
      size_t next = i + 1;
      for (size_t j = points.size() - 1; j > i + 1; --j) {
        if (wristFree(points[i], points[j], false, nullptr)) {
          next = j;
          break;
        }
      }
      route_.push_back(points[next]);
      i = next;
    }
    finishRoute();
    return true;
  }
  why += "; no route of the wrist joints round it found (" + std::to_string(wrist_cells_) +
         " wrist configurations checked)";
  return false;
}

bool Planner::segmentFree(const Eigen::VectorXd& a, const Eigen::VectorXd& b, bool check_ends) {
  if (proxy_ && options_.box_shortcuts && onOneRoutePiece(a, b)) {
    box_query_.check_endpoints = check_ends;
    const SegmentReport report = checkProxySegment(world_, a, b, *proxy_, box_query_);
    ++proxy_shortcut_checks_;
    proxy_samples_ += report.checked;
    if (!report.collision) {
      ++proxy_shortcuts_free_;
      return true;
    }
  }
  return !fullSegment(a, b, check_ends).collision;
}

void Planner::buildGrid() {
  const ArmModel& arm = world_.arm();
  const Eigen::VectorXd& lever = proxy_->leverArms();
  for (int j = 0; j < 3; ++j) {
    const Joint& joint = arm.joints()[j];
    const double range = joint.upper - joint.lower;
    double h = options_.cell_displacement / std::max(lever[j], 1e-6);
    h = std::clamp(h, range / 2e6, range);
    cells_[j] = std::max(1, static_cast<int>(std::ceil(range / h)));
    lower_[j] = joint.lower;
    step_[j] = range / cells_[j];
  }
  for (int d = 0; d < 26; ++d) {
    const GridDirection& o = kGridDirections[d];
    direction_cost_[d] = Eigen::Vector3d(o.dx * step_[0], o.dy * step_[1], o.dz * step_[2]).norm();
  }
  q_cell_ = request_.start;
}

bool Planner::cellFree(GridNode& node) {
  if (node.state == 0) {
    q_cell_.head<3>() = centre(gridCell(node.key));
    ++cells_evaluated_;
    node.state = checkProxy(world_, q_cell_, *proxy_, cell_query_).collision ? 2 : 1;
  }
  return node.state == 1;
}

bool Planner::edgeFree(std::uint64_t a, std::uint64_t b) {
  q_edge_a_ = q_cell_;
  q_edge_b_ = q_cell_;
  q_edge_a_.head<3>() = centre(gridCell(a));
  q_edge_b_.head<3>() = centre(gridCell(b));
  ++edges_checked_;
  const SegmentReport report =
      checkProxySegment(world_, q_edge_a_, q_edge_b_, *proxy_, edge_query_);
  proxy_samples_ += report.checked;
  return !report.collision;
}

bool Planner::freePoint(const Eigen::VectorXd& end, const char* side, std::uint64_t& found,
                        std::string& why) {
  // Cells in order of the distance of their centres from the end's joints 1-3: a best-first
  // flood over face neighbours visits them in exactly that order.
  const Eigen::Vector3d target = end.head<3>();
  struct Entry {
    double d;
    std::uint64_t key;
    bool operator<(const Entry& o) const { return d != o.d ? d > o.d : key > o.key; }
  };
  std::priority_queue<Entry> queue;
  const std::int8_t flood = side[0] == 's' ? 1 : 2;
  auto visit = [&](const GridCell& c) {
    const std::uint64_t key = gridKey(c);
    GridNode& node = table_.at(key);
    if (node.flood == flood) return;
    node.flood = flood;
    queue.push({(centre(c) - target).norm(), key});
  };
  visit(cellContaining(target));
  int attempts = 0, proxy_free = 0;
  long popped = 0;
  double covered = 0.0;
  std::string last_hit;
  // The flood is bounded by the radius, the attempts and a cell budget (so that a wrist box
  // colliding everywhere costs a bounded time).
  const long max_cells = std::max(1L, options_.free_point_cells);
  while (!queue.empty() && attempts < options_.free_point_attempts && popped < max_cells) {
    const Entry e = queue.top();
    queue.pop();
    if (e.d > options_.free_point_radius) break;
    ++popped;
    covered = e.d;
    if ((popped & 31) == 0 && overTime()) break;
    GridNode& node = table_.at(e.key);
    if (cellFree(node)) {
      ++proxy_free;
      const Eigen::VectorXd q = full(centre(gridCell(e.key)), end);
      ++attempts;
      const SegmentReport seg = fullSegment(end, q, true);
      if (!seg.collision) {
        found = e.key;
        return true;
      }
      last_hit = firstPair(seg.report) + " at " + fixed(100.0 * seg.t, 0) + " % of the way";
    }
    const GridCell c = gridCell(e.key);
    for (int j = 0; j < 3; ++j) {
      for (int s : {-1, 1}) {
        GridCell n = c;
        n.i[j] += s;
        if (n.i[j] < 0 || n.i[j] >= cells_[j]) continue;
        visit(n);
      }
    }
  }
  if (timed_out_) return false;
  if (proxy_free == 0) {
    why = "the wrist box (" + box_text_ + " over the wrist motion) collides at every cell within " +
          fixed(covered, 2) + " rad of the " + side + " (" + std::to_string(popped) + " cells)";
  } else {
    why = std::string("no free cell reachable from the ") + side +
          " with the wrist fixed: the nearest " + std::to_string(attempts) +
          " free cells of the wrist-box model (within " + fixed(covered, 2) +
          " rad) cannot be joined by a straight segment; the last collides: " + last_hit;
  }
  return false;
}

bool Planner::fixedWristSearch(const Eigen::VectorXd& end, const Eigen::VectorXd& other,
                               std::vector<Eigen::Vector3d>& chain, std::uint64_t& free_cell,
                               std::string& why) {
  // Lattice points are checked with the full model (the wrist at the end's values); the
  // search is drawn towards the other end, where the arm is usually in the open, and stops
  // at the first centre of a grid cell where the wrist box is free too. The lattice is the
  // grid's centres, then twice and four times finer (it still holds the centres) when the
  // coarser one is shut in near the end.
  const Eigen::Vector3d target = other.head<3>();
  const Eigen::Vector3d here = end.head<3>();
  const double w = std::max(1.0, options_.fixed_wrist_weight);
  CollisionQuery point;
  point.ignore_bodies = request_.ignore_bodies;
  long budget = options_.fixed_wrist_cells;
  int reached = 0;
  double farthest = 0.0;
  std::string last_hit;
  for (int sub = 1; sub <= 4 && budget > 0; sub *= 2) {
    const std::array<int, 3> size{sub * (cells_[0] - 1) + 1, sub * (cells_[1] - 1) + 1,
                                  sub * (cells_[2] - 1) + 1};
    auto position = [&](const GridCell& f) {
      return Eigen::Vector3d(lower_[0] + (0.5 + static_cast<double>(f.i[0]) / sub) * step_[0],
                             lower_[1] + (0.5 + static_cast<double>(f.i[1]) / sub) * step_[1],
                             lower_[2] + (0.5 + static_cast<double>(f.i[2]) / sub) * step_[2]);
    };
    // Points and the edge reaching them are checked when popped (the edges' checks cost the
    // most, but a lazy search wanders among blocked edges in tight places such as shelves).
    GridCellTable table;
    GridOpenList open;
    GridCell home;
    for (int j = 0; j < 3; ++j) {
      home.i[j] = std::clamp(
          static_cast<int>(std::lround((here[j] - lower_[j]) / step_[j] * sub - 0.5 * sub)), 0,
          size[j] - 1);
    }
    for (int d = -1; d < 26; ++d) {  // the end joins the points around it
      const GridCell f = d >= 0 ? gridNeighbour(home, d) : home;
      if (!insideGrid(f, size)) continue;
      const double g = (position(f) - here).norm();
      open.push({g + w * (position(f) - target).norm(), g, gridKey(f), kNoGridParent});
    }
    bool out_of_time = false;
    auto stop = [&] {
      if (budget <= 0) return true;
      out_of_time = (fixed_expansions_ & 15) == 0 && overTime();
      return out_of_time;
    };
    // A closed point is skipped by the search: queued once per parent, a costlier one may
    // still pass.
    auto settle = [&](const GridEntry& e, GridNode& node) {
      const GridCell f = gridCell(e.key);
      const Eigen::VectorXd q = full(position(f), end);
      if (node.state == 0) {
        --budget;
        ++fixed_cells_;
        const CollisionReport r = world_.check(q, request_.opening, request_.held, point);
        node.state = r.collision ? 2 : 1;
        if (r.collision) {
          last_hit = firstPair(r);
        } else {
          ++reached;
          farthest = std::max(farthest, (position(f) - here).norm());
        }
      }
      if (node.state == 2) return false;
      const Eigen::VectorXd from =
          e.parent == kNoGridParent ? end : full(position(gridCell(e.parent)), end);
      const SegmentReport seg = fullSegment(from, q, false);
      if (seg.collision) {
        last_hit = firstPair(seg.report);
        return false;
      }
      ++fixed_expansions_;
      return true;
    };
    std::uint64_t box_free_cell = 0;
    auto isGoal = [&](const GridEntry& e) {
      const GridCell f = gridCell(e.key);
      if (f.i[0] % sub != 0 || f.i[1] % sub != 0 || f.i[2] % sub != 0) return false;
      box_free_cell = gridKey(GridCell{{f.i[0] / sub, f.i[1] / sub, f.i[2] / sub}});
      return cellFree(table_.at(box_free_cell));
    };
    auto stepTo = [&](const GridCell&, int d, const GridCell& n, double g_from,
                      double best) -> std::optional<GridStep> {
      const double g = g_from + direction_cost_[d] / sub;
      // Every (parent, point) candidate stays queued unless much worse: the cheapest one's
      // edge may be blocked.
      if (g > best + 2.0 * direction_cost_[d] / sub) return std::nullopt;
      return GridStep{g, g + w * (position(n) - target).norm()};
    };
    const GridSearchResult found = gridSearch(table, open, size, stop, settle, isGoal, stepTo);
    if (out_of_time) return false;
    if (found.end == GridSearchEnd::Goal) {
      chain.clear();
      for (std::uint64_t k : gridPathTo(table, found.goal)) chain.push_back(position(gridCell(k)));
      free_cell = box_free_cell;
      return true;
    }
    // Out of budget: a finer lattice would not do better.
    if (found.end == GridSearchEnd::Stopped) break;
  }
  why = "searching the 3-D space of joints 1-3 with the full arm and the wrist fixed, " +
        std::to_string(reached) + " free configurations found (up to " + fixed(farthest, 2) +
        " rad away) and none is free for the wrist box" +
        (last_hit.empty() ? std::string() : "; the way out is blocked: " + last_hit);
  return false;
}

bool Planner::connect(const Eigen::VectorXd& end, const Eigen::VectorXd& other, const char* side,
                      std::vector<Eigen::Vector3d>& chain, std::uint64_t& free_cell,
                      std::string& why) {
  std::string straight_why;
  if (freePoint(end, side, free_cell, straight_why)) {
    chain = {centre(gridCell(free_cell))};
    return true;
  }
  if (timed_out_) return false;
  std::string search_why;
  if (options_.fixed_wrist_cells > 0 &&
      fixedWristSearch(end, other, chain, free_cell, search_why)) {
    return true;
  }
  why = straight_why + (search_why.empty() ? std::string() : "; " + search_why);
  return false;
}

Planner::Outcome Planner::astar(std::uint64_t from, std::uint64_t to,
                                std::vector<std::uint64_t>& cells, long max_expansions) {
  // Cells are checked when popped, so cells the search never settles cost nothing.
  ++searches_;
  const long expansions_at_start = expansions_;
  table_.resetSearch();
  const Eigen::Vector3d goal = centre(gridCell(to));
  const double w = std::max(1.0, options_.heuristic_weight);
  GridOpenList open;
  open.push({w * (centre(gridCell(from)) - goal).norm(), 0.0, from, kNoGridParent});
  table_.at(from).g = 0.0;
  Outcome stopped = Outcome::Budget;
  auto stop = [&] {
    if ((expansions_ & 63) == 0 && overTime()) {
      stopped = Outcome::Time;
      return true;
    }
    return cells_evaluated_ > options_.max_cells ||
           (max_expansions >= 0 && expansions_ - expansions_at_start > max_expansions);
  };
  auto settle = [&](const GridEntry& e, GridNode& node) {
    if (e.g > node.g) return false;  // a cheaper way was queued after this one
    if (e.parent != kNoGridParent && !cellFree(node)) return false;
    ++expansions_;
    return true;
  };
  auto isGoal = [&](const GridEntry& e) { return e.key == to; };
  auto stepTo = [&](const GridCell& c, int d, const GridCell&, double g_from,
                    double best) -> std::optional<GridStep> {
    const double g = g_from + direction_cost_[d];
    if (g >= best) return std::nullopt;
    const GridDirection& o = kGridDirections[d];
    const Eigen::Vector3d there =
        centre(c) + Eigen::Vector3d(o.dx * step_[0], o.dy * step_[1], o.dz * step_[2]);
    return GridStep{g, g + w * (there - goal).norm()};
  };
  const GridSearchResult found = gridSearch(table_, open, cells_, stop, settle, isGoal, stepTo);
  if (found.end == GridSearchEnd::Stopped) return stopped;
  if (found.end == GridSearchEnd::Exhausted) return Outcome::Exhausted;
  cells = gridPathTo(table_, to);
  return Outcome::Found;
}

Planner::Outcome Planner::bothWays(std::uint64_t from, std::uint64_t to,
                                   std::vector<std::uint64_t>& cells) {
  for (long budget = std::max(16L, options_.probe_expansions);; budget *= 4) {
    Outcome outcome = astar(from, to, cells, budget);
    if (outcome != Outcome::Budget || cells_evaluated_ > options_.max_cells) return outcome;
    outcome = astar(to, from, cells, budget);
    if (outcome == Outcome::Found) std::reverse(cells.begin(), cells.end());
    if (outcome != Outcome::Budget || cells_evaluated_ > options_.max_cells) return outcome;
  }
}

bool Planner::search(std::uint64_t from, std::uint64_t to, std::vector<std::uint64_t>& cells) {
  auto direction = [&](std::uint64_t a, std::uint64_t b) {
    const GridCell ca = gridCell(a), cb = gridCell(b);
    const int dx = cb.i[0] - ca.i[0], dy = cb.i[1] - ca.i[1], dz = cb.i[2] - ca.i[2];
    return (dx + 1) * 9 + (dy + 1) * 3 + (dz + 1) - ((dx + 1) * 9 + (dy + 1) * 3 + (dz + 1) > 13);
  };
  // The edges of the path are checked in order. A blocked edge is first bypassed by a small
  // search between its two cells (usually a step round a corner); only when that fails is
  // the whole search run again, knowing the blocked edges.
  std::vector<std::uint64_t> detour;
  search_outcome_ = bothWays(from, to, cells);
  if (search_outcome_ != Outcome::Found) return false;
  size_t k = 0;
  while (k + 1 < cells.size()) {
    if (overTime()) {
      search_outcome_ = Outcome::Time;
      return false;
    }
    const int d = direction(cells[k], cells[k + 1]);
    GridNode& a = table_.at(cells[k]);  // both cells are in the table: no insertion here
    GridNode& b = table_.at(cells[k + 1]);
    if (a.edge_free & (1u << d)) {
      ++k;
      continue;
    }
    if (edgeFree(cells[k], cells[k + 1])) {
      a.edge_free |= 1u << d;
      b.edge_free |= 1u << oppositeGridDirection(d);
      ++k;
      continue;
    }
    a.edge_blocked |= 1u << d;
    b.edge_blocked |= 1u << oppositeGridDirection(d);
    ++edges_blocked_;
    if (astar(cells[k], cells[k + 1], detour, options_.detour_expansions) == Outcome::Found) {
      cells.erase(cells.begin() + static_cast<long>(k), cells.begin() + static_cast<long>(k) + 2);
      cells.insert(cells.begin() + static_cast<long>(k), detour.begin(), detour.end());
    } else {
      search_outcome_ = bothWays(from, to, cells);
      if (search_outcome_ != Outcome::Found) return false;
      k = 0;
    }
  }
  return true;
}

void Planner::shortcut(std::vector<Eigen::VectorXd>& path, std::vector<char>& verified) {
  // Greedy: from each waypoint, the farthest later waypoint it sees with the full model.
  std::vector<Eigen::VectorXd> out{path.front()};
  std::vector<char> out_verified;
  size_t i = 0;
  const size_t last = path.size() - 1;
  while (i < last) {
    size_t next = i + 1;
    if (!overTime()) {
      for (size_t j = last; j >= i + 2; --j) {
        if (i == 0 && j == last && options_.try_direct) continue;  // already known to collide
        if (segmentFree(path[i], path[j], false)) {
          next = j;
          break;
        }
      }
    }
    out.push_back(path[next]);
    out_verified.push_back(next == i + 1 ? verified[i] : 1);
    if (next != i + 1) ++shortcuts_;
    i = next;
  }
  path.swap(out);
  verified.swap(out_verified);

  // Random shortcuts between points inside segments: they cut the corners the greedy pass
  // leaves at waypoints. A piece of a checked segment is checked (same samples' spacing).
  std::mt19937_64 rng(request_.seed);
  for (int attempt = 0; attempt < options_.shortcut_attempts && path.size() > 2; ++attempt) {
    if (overTime()) break;
    std::vector<double> cumulative{0.0};
    for (size_t k = 1; k < path.size(); ++k) {
      cumulative.push_back(cumulative.back() + (path[k] - path[k - 1]).norm());
    }
    const double total = cumulative.back();
    if (total <= 0.0) break;
    std::uniform_real_distribution<double> u(0.0, total);
    double sa = u(rng), sb = u(rng);
    if (sa > sb) std::swap(sa, sb);
    auto segmentAt = [&](double s) {
      const size_t k = static_cast<size_t>(
          std::upper_bound(cumulative.begin(), cumulative.end(), s) - cumulative.begin());
      return std::clamp<size_t>(k, 1, path.size() - 1) - 1;
    };
    const size_t ka = segmentAt(sa), kb = segmentAt(sb);
    if (ka == kb) continue;
    auto pointAt = [&](size_t k, double s) -> Eigen::VectorXd {
      const double len = cumulative[k + 1] - cumulative[k];
      const double t = len > 0.0 ? (s - cumulative[k]) / len : 0.0;
      return path[k] + t * (path[k + 1] - path[k]);
    };
    const Eigen::VectorXd a = pointAt(ka, sa), b = pointAt(kb, sb);
    // Only worth it when it is shorter than the path between the two points.
    if ((b - a).norm() >= (sb - sa) - 1e-9) continue;
    if (!segmentFree(a, b, true)) continue;
    std::vector<Eigen::VectorXd> next(path.begin(), path.begin() + static_cast<long>(ka) + 1);
    std::vector<char> next_verified(verified.begin(), verified.begin() + static_cast<long>(ka));
    next.push_back(a);
    next_verified.push_back(verified[ka]);
    next.push_back(b);
    next_verified.push_back(1);
    next_verified.push_back(verified[kb]);
    next.insert(next.end(), path.begin() + static_cast<long>(kb) + 1, path.end());
    next_verified.insert(next_verified.end(), verified.begin() + static_cast<long>(kb) + 1,
                         verified.end());
    path.swap(next);
    verified.swap(next_verified);
    ++shortcuts_;
  }
  // Waypoints that coincide (a shortcut ending on a waypoint) are dropped.
  std::vector<Eigen::VectorXd> clean{path.front()};
  std::vector<char> clean_verified;
  for (size_t k = 1; k < path.size(); ++k) {
    if ((path[k] - clean.back()).norm() < 1e-12) continue;
    clean.push_back(path[k]);
    clean_verified.push_back(verified[k - 1]);
  }
  path.swap(clean);
  verified.swap(clean_verified);
}

MotionResult Planner::run() {
  result_.planner = "handey";
  const ArmModel& arm = world_.arm();
  dof_ = arm.dof();
  const Eigen::VectorXd& start = request_.start;
  const Eigen::VectorXd& goal = request_.goal;
  for (const auto& [field, q] :
       {std::pair<const char*, const Eigen::VectorXd*>{"start", &start}, {"goal", &goal}}) {
    HANDEY_THROW_UNLESS(
        q->size() == dof_, "", field,
        "expected " + std::to_string(dof_) + " joint values, got " + std::to_string(q->size()));
    HANDEY_THROW_UNLESS(q->allFinite(), "", field, "joint value is not finite");
  }
  HANDEY_THROW_UNLESS(std::isfinite(request_.opening), "", "opening", "opening is not finite");
  for (const auto& [name, q] :
       {std::pair<const char*, const Eigen::VectorXd*>{"start", &start}, {"goal", &goal}}) {
    for (int j = 0; j < dof_; ++j) {
      const Joint& joint = arm.joints()[j];
      if ((*q)[j] < joint.lower - 1e-9 || (*q)[j] > joint.upper + 1e-9) {
        return finish(MotionStatus::OutOfLimits, std::string(name) + " joint " + joint.name +
                                                     " = " + fixed((*q)[j], 4) + " is outside [" +
                                                     fixed(joint.lower, 4) + ", " +
                                                     fixed(joint.upper, 4) + "]");
      }
    }
  }
  full_query_.resolution = request_.resolution;
  full_query_.ignore_bodies = request_.ignore_bodies;
  CollisionQuery point;
  point.ignore_bodies = request_.ignore_bodies;
  const CollisionReport at_start = world_.check(start, request_.opening, request_.held, point);
  if (at_start.collision) {
    result_.colliding_pair = at_start.pairs.front();
    return finish(MotionStatus::StartInCollision,
                  "the start is in collision: " + firstPair(at_start));
  }
  const CollisionReport at_goal = world_.check(goal, request_.opening, request_.held, point);
  if (at_goal.collision) {
    result_.colliding_pair = at_goal.pairs.front();
    return finish(MotionStatus::GoalInCollision, "the goal is in collision: " + firstPair(at_goal));
  }
  Clock::time_point phase = Clock::now();
  if (options_.try_direct) {
    const bool free = !fullSegment(start, goal, false).collision;
    ms_direct_ = msSince(phase);
    if (free) {
      result_.path = {start, goal};
      return finish(MotionStatus::Solved);
    }
  }
  if (dof_ <= kBase) {
    return finish(MotionStatus::AssumptionFailed,
                  "the 3+3 planner needs an arm with more than 3 joints (this one has " +
                      std::to_string(dof_) + ")");
  }

  {
    std::string why;
    if (!planWristRoute(why)) {
      if (timed_out_) {
        return finish(MotionStatus::NoPath, "time limit of " + fixed(request_.time_limit_s, 3) +
                                                " s reached while planning the wrist's route");
      }
      return finish(MotionStatus::AssumptionFailed, why);
    }
  }

  phase = Clock::now();
  box_ = boxAlongRoute(world_, start, route_, request_.opening, request_.held, options_);
  box_text_ = fixed(box_.box.size.x(), 2) + " x " + fixed(box_.box.size.y(), 2) + " x " +
              fixed(box_.box.size.z(), 2) + " m";
  proxy_ = makeProxy(world_, kBoxLink, {box_.box});
  cell_query_.ignore_bodies = request_.ignore_bodies;
  edge_query_.resolution =
      options_.edge_resolution > 0.0 ? options_.edge_resolution : request_.resolution;
  edge_query_.check_endpoints = false;
  edge_query_.ignore_bodies = request_.ignore_bodies;
  box_query_ = edge_query_;
  box_query_.resolution = request_.resolution;
  buildGrid();
  grid_used_ = true;
  ms_box_ = msSince(phase);
  phase = Clock::now();

  std::vector<Eigen::Vector3d> chain_s, chain_g;
  std::uint64_t from = 0, to = 0;
  std::string why;
  const bool free_points = connect(start, goal, "start", chain_s, from, why) &&
                           connect(goal, start, "goal", chain_g, to, why);
  ms_free_ = msSince(phase);
  if (!free_points) {
    if (timed_out_) {
      return finish(MotionStatus::NoPath, "time limit of " + fixed(request_.time_limit_s, 3) +
                                              " s reached while looking for free points");
    }
    return finish(MotionStatus::AssumptionFailed, why);
  }
  phase = Clock::now();
  std::vector<std::uint64_t> cells;
  const bool found = search(from, to, cells);
  ms_search_ = msSince(phase);
  if (!found) {
    if (timed_out_ || search_outcome_ == Outcome::Time) {
      return finish(MotionStatus::NoPath,
                    "time limit of " + fixed(request_.time_limit_s, 3) + " s reached after " +
                        std::to_string(cells_evaluated_) + " cells of the 3-D space");
    }
    if (search_outcome_ == Outcome::Budget) {
      return finish(MotionStatus::NoPath,
                    "no path in the 3-D space of joints 1-3 for the wrist-box model (" + box_text_ +
                        ") within the budget of " + std::to_string(options_.max_cells) + " cells");
    }
    return finish(MotionStatus::AssumptionFailed,
                  "no path in the 3-D space of joints 1-3 for the wrist-box model (" + box_text_ +
                      ") between the free points near the start and the goal: the free region "
                      "around one of them is closed (" +
                      std::to_string(cells_evaluated_) + " cells evaluated)");
  }

  // Waypoints: the ends with their own wrists, the grid path with the wrist along its route
  // by the travelled fraction. The grid path's corners and the route's turns become
  // waypoints; between them both move linearly, so collinear runs collapse to their ends.
  std::vector<Eigen::Vector3d> base;
  for (std::uint64_t k : cells) base.push_back(centre(gridCell(k)));
  std::vector<double> travelled{0.0};
  for (size_t k = 1; k < base.size(); ++k) {
    travelled.push_back(travelled.back() + (base[k] - base[k - 1]).norm());
  }
  const double total = travelled.back();
  std::vector<Eigen::VectorXd> path{start};
  std::vector<char> verified;  // per segment: certified (full model, or the box at resolution)
  auto addWaypoint = [&](const Eigen::Vector3d& q3, const Eigen::VectorXd& wrist, bool checked) {
    Eigen::VectorXd q(dof_);
    q.head<3>() = q3;
    q.tail(dof_ - kBase) = wrist;
    path.push_back(q);
    verified.push_back(checked);
  };
  // The fixed-wrist connections (every edge checked with the full model).
  for (size_t k = 0; k + 1 < chain_s.size(); ++k) addWaypoint(chain_s[k], route_.front(), true);
  // Grid edges were checked with the approximate arm; at the request's resolution that
  // certifies the whole arm along them, whatever the wrist does along its route.
  const bool grid_certified = edge_query_.resolution <= request_.resolution;
  addWaypoint(base.front(), route_.front(), true);  // the start's connection was checked
  if (total <= 0.0) {
    // One cell, free for the box: the wrist follows its route in place.
    for (size_t k = 1; k < route_.size(); ++k) addWaypoint(base.front(), route_[k], true);
  } else {
    std::vector<double> events;
    for (size_t k = 1; k < base.size(); ++k) events.push_back(travelled[k] / total);
    for (size_t k = 1; k + 1 < route_.size(); ++k) {
      events.push_back(route_length_[k] / route_length_.back());
    }
    std::sort(events.begin(), events.end());
    std::vector<Eigen::VectorXd> points{path.back()};
    size_t seg = 0;
    for (double f : events) {
      if (f <= 0.0) continue;
      const double s_at = f * total;
      while (seg + 2 < base.size() && travelled[seg + 1] < s_at) ++seg;
      const double piece = travelled[seg + 1] - travelled[seg];
      const double t = piece > 0.0 ? std::clamp((s_at - travelled[seg]) / piece, 0.0, 1.0) : 0.0;
      Eigen::VectorXd q(dof_);
      q.head<3>() = base[seg] + t * (base[seg + 1] - base[seg]);
      q.tail(dof_ - kBase) = wristAt(f);
      if ((q - points.back()).norm() > 1e-12) points.push_back(q);
    }
    for (size_t k = 1; k < points.size(); ++k) {
      const bool corner = k + 1 == points.size() || ((points[k] - points[k - 1]).normalized() -
                                                     (points[k + 1] - points[k]).normalized())
                                                            .norm() > 1e-9;
      if (corner) {
        path.push_back(points[k]);
        verified.push_back(grid_certified);
      }
    }
  }
  for (size_t k = chain_g.size() - 1; k-- > 0;) addWaypoint(chain_g[k], route_.back(), true);
  path.push_back(goal);
  verified.push_back(true);  // the goal's connection was checked (in the other direction)

  phase = Clock::now();
  const long full_before = full_samples_, proxy_before = proxy_samples_;
  shortcut(path, verified);
  ms_shortcut_ = msSince(phase);
  result_.stats.emplace_back("shortcut_full_samples",
                             static_cast<double>(full_samples_ - full_before));
  result_.stats.emplace_back("shortcut_box_samples",
                             static_cast<double>(proxy_samples_ - proxy_before));
  phase = Clock::now();

  // The last check, with the full model: every segment, or those not yet certified.
  for (size_t k = 0; k + 1 < path.size(); ++k) {
    if (verified[k] && !options_.final_full_check) continue;
    const SegmentReport seg = fullSegment(path[k], path[k + 1], true);
    if (seg.collision) {
      return finish(MotionStatus::AssumptionFailed,
                    "the path found for the wrist-box model fails the full-model check: " +
                        firstPair(seg.report) + " on segment " + std::to_string(k));
    }
    verified[k] = 1;
  }
  ms_final_ = msSince(phase);
  result_.path = std::move(path);
  return finish(MotionStatus::Solved);
}

}  // namespace

WristBox wristBox(const CollisionWorld& world, const Eigen::VectorXd& start,
                  const Eigen::VectorXd& goal, double opening, const std::optional<HeldPart>& held,
                  const ThreePlusThreeOptions& options) {
  const int dof = world.arm().dof();
  HANDEY_THROW_UNLESS(dof > kBase, "", "arm", "needs more than 3 joints");
  HANDEY_THROW_UNLESS(start.size() == dof && start.allFinite(), "", "start",
                      "expected " + std::to_string(dof) + " finite joint values");
  HANDEY_THROW_UNLESS(goal.size() == dof && goal.allFinite(), "", "goal",
                      "expected " + std::to_string(dof) + " finite joint values");
  return boxAlongRoute(world, start, {start.tail(dof - kBase), goal.tail(dof - kBase)}, opening,
                       held, options);
}

MotionResult planThreePlusThree(const CollisionWorld& world, const MotionRequest& request,
                                const ThreePlusThreeOptions& options) {
  Planner planner(world, request, options);
  return planner.run();
}

}  // namespace handey
