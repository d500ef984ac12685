#pragma once
// The paper's gross-motion planner (section 4.5, "3+3"): the last three links, the hand and
// the held part enclosed in one box over the whole wrist motion, a lazily built 3-D
// configuration space of the first three joints for that approximate arm, free points near
// the start and the goal joined to them with the wrist fixed, the wrist interpolated along
// the searched path, and the whole shortcut. Never more than three dimensions are searched.

#include <Eigen/Core>

#include "core/collision/collision_world.hpp"
#include "core/planning/motion_types.hpp"
#include "core/planning/proxy_arm.hpp"

namespace handey {

struct ThreePlusThreeOptions {
  /// Grid step: no point of the approximate arm moves more than this (metres) between two
  /// neighbouring cell centres (from the lever arms of joints 1-3 over links 1-3 and the box).
  double cell_displacement = 0.06;
  /// Cartesian resolution of the approximate arm's edge checks; 0 = the request's resolution,
  /// so the approximate arm is as safe along the grid path as the full model would be.
  double edge_resolution = 0.0;
  /// Wrist samples for the box: consecutive samples move no point of the wrist, hand or held
  /// part more than twice this (metres) relative to link 3; the box is padded by it.
  double wrist_box_padding = 0.005;
  /// Extra margin added on every side of the wrist box (metres).
  double wrist_box_margin = 0.0;
  /// A*: f = g + weight * h. Above 1 trades path length (shortened afterwards anyway) for far
  /// fewer evaluated cells.
  double heuristic_weight = 2.0;
  /// Free points: cells farther than this (joint-space distance over joints 1-3, radians)
  /// from the start or goal are not tried.
  double free_point_radius = 1.2;
  /// Free points: at most this many cells tried (in order of distance) on each side.
  long free_point_cells = 2000;
  /// Free points: at most this many straight full-model connections tried on each side.
  int free_point_attempts = 8;
  /// When no straight connection works, the paper's way: a search in the 3-D space of joints
  /// 1-3 with the full arm and the wrist fixed, from the end to the first cell free for the
  /// box, checking at most this many configurations (0: no such search).
  long fixed_wrist_cells = 1000;
  /// That search's A* weight (it is drawn towards the other end of the motion).
  double fixed_wrist_weight = 2.0;
  /// When the straight interpolation of the wrist collides with the arm itself (those pairs
  /// depend on the wrist joints alone), a route of the wrist joints round the collision is
  /// searched in their own 3-D space, checking at most this many wrist configurations; the
  /// wrist then follows that route (0: no such search).
  long wrist_route_cells = 2000;
  /// Random shortcuts after the greedy pass (seeded by the request). Few: after the greedy
  /// pass they shorten paths by well under 1 % (measured) and each costs a segment check.
  int shortcut_attempts = 4;
  /// Cells the search may evaluate before it reports no path (status NoPath).
  int max_cells = 50000;
  /// The search runs from each end in turn with budgets of this many expansions, growing
  /// fourfold: an end shut in a small free region is found out by exhausting it.
  long probe_expansions = 500;
  /// A grid edge found blocked is bypassed by a search of at most this many expansions
  /// between its two cells before the whole search is run again.
  long detour_expansions = 400;
  /// Try the straight start-goal segment with the full model first.
  bool try_direct = true;
  /// Shortcuts whose ends have their wrists on the wrist interpolation are checked with the
  /// approximate arm first (cheaper, and its displacement bound leaves out the wrist): when it
  /// is free, so is the whole arm. Otherwise, and when false, with the full model.
  bool box_shortcuts = true;
  /// The last pass checks every segment of the path with the full model (world.checkSegment
  /// at the request's resolution). false: only those not yet checked with the full model or
  /// certified by the approximate arm.
  bool final_full_check = false;
};

/// Plans with the paper's 3+3 method:
///  1. the straight segment start-goal with the full model; when free, that is the answer;
///  2. the pairs among link 3, the wrist links, the hand and the held part, which depend on
///     the wrist alone, checked once along the wrist interpolation;
///  3. the wrist box (wristBox) on link 3, and the approximate arm: links 0-3 plus the box;
///  4. free points: the cells nearest the start (goal) free for the approximate arm that a
///     straight segment with the wrist at the start's (goal's) values reaches, checked with
///     the full model; when there is none, the paper's connection: a search in the 3-D space
///     of joints 1-3 with the full arm and the wrist fixed, out to a cell free for the box;
///  5. a lazy weighted A* between the free points over the grid of joints 1-3 (cells and
///     edges checked with the approximate arm only when the search needs them, run from each
///     end in turn so that an end shut in a small region fails fast), the wrist interpolated
///     along it in proportion to the travelled fraction;
///  6. greedy and a few seeded random shortcuts.
/// Every segment of the returned path has passed a check at request.resolution that covers
/// the whole arm with request.opening, .held and .ignore_bodies: world.checkSegment (full
/// model), or checkProxySegment (proxy_arm.hpp) where both ends' wrists lie on the wrist
/// interpolation (the box then encloses every wrist value on the segment, and step 2 covers the
/// wrist's own pairs); with options.final_full_check every segment is checked with the full model
/// too. Statuses: Solved; StartInCollision / GoalInCollision (colliding_pair set); OutOfLimits
/// (reason names the joint); AssumptionFailed with the reason when the method does not apply
/// (the wrist motion collides with the arm itself, the wrist box collides all around an end
/// and no fixed-wrist way out is found, the free regions of the approximate arm around the
/// two ends are not connected); NoPath on time out or when the search budget is spent.
/// Deterministic for a given request.seed unless the time limit cuts it short. Stats (names,
/// values): grid_used, cells_evaluated, expansions, edges_checked, edges_blocked,
/// fixed_wrist_cells, full_segments, full_samples, proxy_samples, shortcuts, box_x/y/z,
/// box_samples, grid_x/y/z, waypoints, and the milliseconds of each phase (ms_*).
/// Throws InputError for start/goal of the wrong size or with NaN, a NaN opening, an unknown
/// held part or ignored body.
MotionResult planThreePlusThree(const CollisionWorld& world, const MotionRequest& request,
                                const ThreePlusThreeOptions& options = {});

/// The wrist box of the 3+3 planner (exposed for tests and display): a box on
/// links()[3] enclosing links 4.., the gripper at `opening` and the held part at every wrist
/// configuration on the straight interpolation of joints 4.. from `start` to `goal`.
struct WristBox {
  ProxyBox box;
  int samples = 0;       ///< wrist configurations sampled
  double padding = 0.0;  ///< added on every side to cover the motion between samples
};
WristBox wristBox(const CollisionWorld& world, const Eigen::VectorXd& start,
                  const Eigen::VectorXd& goal, double opening, const std::optional<HeldPart>& held,
                  const ThreePlusThreeOptions& options = {});

}  // namespace handey
