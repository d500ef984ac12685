#include "core/planning/ompl_planner.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateProjections.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/datastructures/GreedyKCenters.h>
#include <ompl/datastructures/NearestNeighborsGNAT.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/est/BiEST.h>
#include <ompl/geometric/planners/est/EST.h>
#include <ompl/geometric/planners/kpiece/BKPIECE1.h>
#include <ompl/geometric/planners/kpiece/KPIECE1.h>
#include <ompl/geometric/planners/kpiece/LBKPIECE1.h>
#include <ompl/geometric/planners/pdst/PDST.h>
#include <ompl/geometric/planners/prm/LazyPRM.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/geometric/planners/sbl/SBL.h>
#include <ompl/geometric/planners/stride/STRIDE.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <sstream>
#include <unordered_set>

#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"

namespace handey {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;
using Clock = std::chrono::steady_clock;

// ---- seeds -------------------------------------------------------------------------------

std::uint64_t splitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Independent seeds for every generator of one call, drawn in the (deterministic) order the
// generators are created, all from request.seed and nothing global: OMPL's RNG::setSeed seeds
// only the process-wide seed generator, and only before the first RNG exists.
class SeedStream {
 public:
  explicit SeedStream(std::uint64_t seed) : seed_(seed) {}
  std::uint32_t next() {
    const std::uint64_t n = count_.fetch_add(1, std::memory_order_relaxed) + 1;
    return static_cast<std::uint32_t>(splitMix64(seed_ ^ splitMix64(n)) >> 32);
  }

 private:
  std::uint64_t seed_;
  std::atomic<std::uint64_t> count_{0};
};

// ---- what one call shares between OMPL's callbacks ---------------------------------------

// Exact bit patterns of a segment's two ends, the smaller end first (checkSegment samples the
// same configurations either way).
struct SegmentKey {
  std::vector<double> values;
  bool operator==(const SegmentKey& other) const { return values == other.values; }
};
struct SegmentKeyHash {
  size_t operator()(const SegmentKey& key) const {
    std::uint64_t h = 0x84222325CBF29CE4ull;
    for (double v : key.values) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, &v, sizeof bits);
      h = splitMix64(h ^ bits);
    }
    return static_cast<size_t>(h);
  }
};

struct Context {
  Context(const CollisionWorld& w, const MotionRequest& r) : world(w), request(r), seeds(r.seed) {
    state_query.ignore_bodies = r.ignore_bodies;
    segment_query.resolution = r.resolution;
    segment_query.check_endpoints = false;
    segment_query.ignore_bodies = r.ignore_bodies;
  }

  bool stateFree(const Eigen::VectorXd& q) const {
    state_checks.fetch_add(1, std::memory_order_relaxed);
    return !world.check(q, request.opening, request.held, state_query).collision;
  }
  SegmentReport segment(const Eigen::VectorXd& a, const Eigen::VectorXd& b, bool earliest,
                        bool endpoints) const {
    SegmentQuery query = segment_query;
    query.earliest = earliest;
    query.check_endpoints = endpoints;
    segment_checks.fetch_add(1, std::memory_order_relaxed);
    SegmentReport report = world.checkSegment(a, b, request.opening, request.held, query);
    segment_configs.fetch_add(report.checked, std::memory_order_relaxed);
    return report;
  }

  static SegmentKey key(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const bool swap =
        std::lexicographical_compare(b.data(), b.data() + b.size(), a.data(), a.data() + a.size());
    const Eigen::VectorXd& first = swap ? b : a;
    const Eigen::VectorXd& second = swap ? a : b;
    SegmentKey out;
    out.values.assign(first.data(), first.data() + first.size());
    out.values.insert(out.values.end(), second.data(), second.data() + second.size());
    return out;
  }
  // A segment whose interior and second end passed checkSegment at the request's resolution.
  void rememberFree(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
    SegmentKey k = key(a, b);
    std::lock_guard<std::mutex> lock(mutex);
    free_segments.insert(std::move(k));
  }
  bool knownFree(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
    const SegmentKey k = key(a, b);
    std::lock_guard<std::mutex> lock(mutex);
    return free_segments.count(k) > 0;
  }

  const CollisionWorld& world;
  const MotionRequest& request;
  CollisionQuery state_query;
  SegmentQuery segment_query;
  SeedStream seeds;
  // Atomic and locked because PRM searches its roadmap in a second thread (which does not
  // check collisions today, but nothing in OMPL promises that).
  mutable std::atomic<long> state_checks{0};
  mutable std::atomic<long> segment_checks{0};
  mutable std::atomic<long> segment_configs{0};
  mutable std::atomic<long> samples{0};
  mutable std::mutex mutex;
  mutable std::unordered_set<SegmentKey, SegmentKeyHash> free_segments;
};

Eigen::VectorXd toVector(const ob::State* state, int dof) {
  const double* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
  return Eigen::Map<const Eigen::VectorXd>(values, dof);
}

void fromVector(const Eigen::VectorXd& q, ob::State* state) {
  double* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
  for (Eigen::Index i = 0; i < q.size(); ++i) values[i] = q[i];
}

// ---- OMPL callbacks ----------------------------------------------------------------------

class ValidityChecker : public ob::StateValidityChecker {
 public:
  ValidityChecker(const ob::SpaceInformationPtr& si, const Context& context, int dof)
      : ob::StateValidityChecker(si), context_(context), dof_(dof) {}
  bool isValid(const ob::State* state) const override {
    return context_.stateFree(toVector(state, dof_));
  }

 private:
  const Context& context_;
  int dof_;
};

// Motions checked by CollisionWorld::checkSegment, whose resolution bounds the Cartesian travel
// of every point of the arm between checked configurations (OMPL's DiscreteMotionValidator
// bounds a joint-space distance, which says nothing of how far the gripper moves).
class SegmentValidator : public ob::MotionValidator {
 public:
  SegmentValidator(const ob::SpaceInformationPtr& si, const Context& context, int dof)
      : ob::MotionValidator(si), context_(context), dof_(dof) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const Eigen::VectorXd a = toVector(s1, dof_), b = toVector(s2, dof_);
    // The far end first: a sample that lands in an obstacle fails at the cost of one check.
    const bool ok = context_.stateFree(b) && !context_.segment(a, b, false, false).collision;
    if (!ok) {
      ++invalid_;
      return false;
    }
    ++valid_;
    context_.rememberFree(a, b);
    return true;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const Eigen::VectorXd a = toVector(s1, dof_), b = toVector(s2, dof_);
    // earliest: every sample before the reported one was checked and is free.
    const SegmentReport report = context_.segment(a, b, true, false);
    double t_free = -1.0;
    if (report.collision) {
      t_free = report.t - 1.0 / report.steps;
    } else if (!context_.stateFree(b)) {
      t_free = report.steps > 1 ? 1.0 - 1.0 / report.steps : 0.0;
    }
    if (t_free < 0.0) {
      ++valid_;
      context_.rememberFree(a, b);
      return true;
    }
    t_free = std::max(0.0, t_free);
    if (last_valid.first != nullptr) {
      si_->getStateSpace()->interpolate(s1, s2, t_free, last_valid.first);
    }
    last_valid.second = t_free;
    ++invalid_;
    return false;
  }

 private:
  const Context& context_;
  int dof_;
};

// Uniform sampling inside the joint limits from a generator seeded by the request.
class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed, std::atomic<long>& count)
      : ob::RealVectorStateSampler(space), count_(count) {
    rng_.setLocalSeed(seed);
  }
  void sampleUniform(ob::State* state) override {
    count_.fetch_add(1, std::memory_order_relaxed);
    ob::RealVectorStateSampler::sampleUniform(state);
  }
  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    count_.fetch_add(1, std::memory_order_relaxed);
    ob::RealVectorStateSampler::sampleUniformNear(state, near, distance);
  }
  void sampleGaussian(ob::State* state, const ob::State* mean, double std_dev) override {
    count_.fetch_add(1, std::memory_order_relaxed);
    ob::RealVectorStateSampler::sampleGaussian(state, mean, std_dev);
  }

 private:
  std::atomic<long>& count_;
};

// The joint space. Its default projection (KPIECE, SBL, PDST, STRIDE grid their search in
// it) is the first three joints, which place the wrist, instead of OMPL's random linear
// projection, whose matrix would come from an unseeded generator.
class JointSpace : public ob::RealVectorStateSpace {
 public:
  explicit JointSpace(int dof) : ob::RealVectorStateSpace(static_cast<unsigned>(dof)) {}
  void registerProjections() override {
    std::vector<unsigned> components;
    for (unsigned i = 0; i < std::min(3u, getDimension()); ++i) components.push_back(i);
    registerDefaultProjection(
        std::make_shared<ob::RealVectorOrthogonalProjectionEvaluator>(this, components));
  }
};

// ---- re-seeding the planners' own generators ---------------------------------------------

// A planner whose protected rng_ (goal bias, tree selection...) takes the next seed.
template <class Planner>
class Reseeded : public Planner {
 public:
  Reseeded(const ob::SpaceInformationPtr& si, SeedStream& seeds) : Planner(si) {
    this->rng_.setLocalSeed(seeds.next());
  }
};

// KPIECE's grid (Discretization) keeps its generator private. A pointer to a private member
// may be named in an explicit instantiation ([temp.spec]/6 of C++17: access is not checked
// there), which hands it to a friend function. Compile-time checked: if OMPL renames the
// member, this stops compiling rather than silently losing reproducibility.
template <typename Tag, typename Tag::type kMember>
struct ExposePrivate {
  friend typename Tag::type privateMember(Tag /*tag*/) { return kMember; }
};

class SeededKpiece1 : public og::KPIECE1 {
 public:
  using Disc = decltype(disc_);
  SeededKpiece1(const ob::SpaceInformationPtr& si, SeedStream& seeds);
  void setup() override;

 private:
  std::uint32_t disc_seed_;
};
class SeededBkpiece1 : public og::BKPIECE1 {
 public:
  using Disc = decltype(dStart_);
  SeededBkpiece1(const ob::SpaceInformationPtr& si, SeedStream& seeds);
  void setup() override;

 private:
  std::uint32_t start_seed_, goal_seed_;
};
class SeededLbkpiece1 : public og::LBKPIECE1 {
 public:
  using Disc = decltype(dStart_);
  SeededLbkpiece1(const ob::SpaceInformationPtr& si, SeedStream& seeds);
  void setup() override;

 private:
  std::uint32_t start_seed_, goal_seed_;
};

struct Kpiece1DiscRng {
  using type = ompl::RNG SeededKpiece1::Disc::*;
  friend type privateMember(Kpiece1DiscRng);
};
struct Bkpiece1DiscRng {
  using type = ompl::RNG SeededBkpiece1::Disc::*;
  friend type privateMember(Bkpiece1DiscRng);
};
struct Lbkpiece1DiscRng {
  using type = ompl::RNG SeededLbkpiece1::Disc::*;
  friend type privateMember(Lbkpiece1DiscRng);
};
template struct ExposePrivate<Kpiece1DiscRng, &SeededKpiece1::Disc::rng_>;
template struct ExposePrivate<Bkpiece1DiscRng, &SeededBkpiece1::Disc::rng_>;
template struct ExposePrivate<Lbkpiece1DiscRng, &SeededLbkpiece1::Disc::rng_>;

SeededKpiece1::SeededKpiece1(const ob::SpaceInformationPtr& si, SeedStream& seeds)
    : og::KPIECE1(si) {
  rng_.setLocalSeed(seeds.next());
  disc_seed_ = seeds.next();
}
void SeededKpiece1::setup() {
  og::KPIECE1::setup();
  (disc_.*privateMember(Kpiece1DiscRng{})).setLocalSeed(disc_seed_);
}
SeededBkpiece1::SeededBkpiece1(const ob::SpaceInformationPtr& si, SeedStream& seeds)
    : og::BKPIECE1(si) {
  rng_.setLocalSeed(seeds.next());
  start_seed_ = seeds.next();
  goal_seed_ = seeds.next();
}
void SeededBkpiece1::setup() {
  og::BKPIECE1::setup();
  (dStart_.*privateMember(Bkpiece1DiscRng{})).setLocalSeed(start_seed_);
  (dGoal_.*privateMember(Bkpiece1DiscRng{})).setLocalSeed(goal_seed_);
}
SeededLbkpiece1::SeededLbkpiece1(const ob::SpaceInformationPtr& si, SeedStream& seeds)
    : og::LBKPIECE1(si) {
  rng_.setLocalSeed(seeds.next());
  start_seed_ = seeds.next();
  goal_seed_ = seeds.next();
}
void SeededLbkpiece1::setup() {
  og::LBKPIECE1::setup();
  (dStart_.*privateMember(Lbkpiece1DiscRng{})).setLocalSeed(start_seed_);
  (dGoal_.*privateMember(Lbkpiece1DiscRng{})).setLocalSeed(goal_seed_);
}

// STRIDE samples from its GNAT tree, whose shape depends on the pivots a GreedyKCenters picks
// with its own generator. Both members are protected: a pointer to a protected member formed
// through a derived class reaches them legally.
template <typename T>
struct KCentersAccess : ompl::GreedyKCenters<T> {
  static ompl::RNG& rng(ompl::GreedyKCenters<T>& centers) {
    return centers.*(&KCentersAccess::rng_);
  }
};
template <typename T>
struct GnatAccess : ompl::NearestNeighborsGNAT<T> {
  static ompl::RNG& pivotRng(ompl::NearestNeighborsGNAT<T>& gnat) {
    return KCentersAccess<T>::rng(gnat.*(&GnatAccess::pivotSelector_));
  }
};

class SeededStride : public og::STRIDE {
 public:
  SeededStride(const ob::SpaceInformationPtr& si, SeedStream& seeds) : og::STRIDE(si) {
    rng_.setLocalSeed(seeds.next());
    tree_seed_ = seeds.next();
  }
  void setup() override {
    og::STRIDE::setup();
    if (tree_) GnatAccess<Motion*>::pivotRng(*tree_).setLocalSeed(tree_seed_);
  }

 private:
  std::uint32_t tree_seed_;
};

// LazyPRM has no generator of its own: its samples come from the seeded state sampler.
class PlainLazyPrm : public og::LazyPRM {
 public:
  PlainLazyPrm(const ob::SpaceInformationPtr& si, SeedStream& /*seeds*/) : og::LazyPRM(si) {}
};

using PlannerFactory = ob::PlannerPtr (*)(const ob::SpaceInformationPtr&, SeedStream&);

template <class P>
ob::PlannerPtr make(const ob::SpaceInformationPtr& si, SeedStream& seeds) {
  return std::make_shared<P>(si, seeds);
}

struct PlannerEntry {
  const char* name;
  PlannerFactory factory;
};

const std::vector<PlannerEntry>& planners() {
  static const std::vector<PlannerEntry> entries = {
      {"RRTConnect", &make<Reseeded<og::RRTConnect>>},
      {"RRT", &make<Reseeded<og::RRT>>},
      {"RRTstar", &make<Reseeded<og::RRTstar>>},
      {"PRM", &make<Reseeded<og::PRM>>},
      {"LazyPRM", &make<PlainLazyPrm>},
      {"KPIECE1", &make<SeededKpiece1>},
      {"BKPIECE1", &make<SeededBkpiece1>},
      {"LBKPIECE1", &make<SeededLbkpiece1>},
      {"EST", &make<Reseeded<og::EST>>},
      {"BiEST", &make<Reseeded<og::BiEST>>},
      {"SBL", &make<Reseeded<og::SBL>>},
      {"STRIDE", &make<SeededStride>},
      {"PDST", &make<Reseeded<og::PDST>>},
  };
  return entries;
}

// The path simplifier, its generator (random vertex pairs, shortcut points) seeded.
class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

void silenceOmplOnce() {
  static std::once_flag once;
  std::call_once(once, [] { ompl::msg::setLogLevel(ompl::msg::LOG_NONE); });
}

// Rejects what would make a planner misbehave: wrong size or NaN throws, outside the limits
// is a result.
bool checkLimits(const ArmModel& arm, const Eigen::VectorXd& q, const char* field,
                 std::string& reason) {
  HANDEY_THROW_UNLESS(
      q.size() == arm.dof(), "", field,
      "expected " + std::to_string(arm.dof()) + " joint values, got " + std::to_string(q.size()));
  HANDEY_THROW_UNLESS(q.allFinite(), "", field, "joint values must be finite");
  for (int i = 0; i < arm.dof(); ++i) {
    const Joint& joint = arm.joints()[static_cast<size_t>(i)];
    if (q[i] < joint.lower - 1e-12 || q[i] > joint.upper + 1e-12) {
      reason = std::string(field) + ": joint " + std::to_string(i + 1) + " (" + joint.name +
               ") = " + shortNumber(q[i]) + " outside its limits [" + shortNumber(joint.lower) +
               ", " + shortNumber(joint.upper) + "]";
      return false;
    }
  }
  return true;
}

void addStats(MotionResult& result, const Context& context) {
  const auto states = static_cast<double>(context.state_checks.load());
  const auto configs = static_cast<double>(context.segment_configs.load());
  result.stats.emplace_back("collision_checks", states + configs);
  result.stats.emplace_back("state_checks", states);
  result.stats.emplace_back("segment_checks", static_cast<double>(context.segment_checks.load()));
  result.stats.emplace_back("samples", static_cast<double>(context.samples.load()));
  result.stats.emplace_back("seed", static_cast<double>(context.request.seed));
}

// True when every segment passed checkSegment at the request's resolution: those the
// validator passed are known; the others (pieces of segments the simplifier cut) are checked
// now, ends included.
bool pathFree(const Context& context, const std::vector<Eigen::VectorXd>& path) {
  for (size_t i = 1; i < path.size(); ++i) {
    if (context.knownFree(path[i - 1], path[i])) continue;
    if (context.segment(path[i - 1], path[i], false, true).collision) return false;
  }
  return true;
}

std::vector<Eigen::VectorXd> toPath(const og::PathGeometric& path, const MotionRequest& request,
                                    int dof) {
  std::vector<Eigen::VectorXd> out;
  out.reserve(path.getStateCount());
  for (size_t i = 0; i < path.getStateCount(); ++i) {
    out.push_back(toVector(path.getState(static_cast<unsigned>(i)), dof));
  }
  // The planners copy the start and goal states bit for bit; state it in the result.
  if (out.empty() || out.front() != request.start) out.insert(out.begin(), request.start);
  if (out.back() != request.goal) out.push_back(request.goal);
  return out;
}

// Shortcuts within the budget. OMPL's simplify() ends with a B-spline that multiplies the
// waypoints (each a stop under per-segment time parameterization), so the steps are run here.
void simplifyPath(og::PathSimplifier& simplifier, og::PathGeometric& path,
                  const ob::PlannerTerminationCondition& ptc) {
  simplifier.reduceVertices(path);
  simplifier.collapseCloseVertices(path);
  for (int round = 0; round < 5 && !ptc; ++round) {
    const bool reduced = simplifier.reduceVertices(path);
    const bool shortened = !ptc && simplifier.shortcutPath(path);
    if (!reduced && !shortened) break;
  }
  if (!ptc) simplifier.reduceVertices(path);
}

}  // namespace

std::vector<std::string> omplPlannerNames() {
  std::vector<std::string> names;
  for (const PlannerEntry& entry : planners()) names.emplace_back(entry.name);
  return names;
}

MotionResult planOmpl(const CollisionWorld& world, const MotionRequest& request,
                      const OmplOptions& options) {
  const Clock::time_point t0 = Clock::now();
  silenceOmplOnce();

  const PlannerEntry* entry = nullptr;
  for (const PlannerEntry& e : planners()) {
    if (options.planner == e.name) entry = &e;
  }
  if (entry == nullptr) {
    std::string known;
    for (const std::string& name : omplPlannerNames()) known += (known.empty() ? "" : ", ") + name;
    throw InputError("", "planner",
                     "unknown OMPL planner '" + options.planner + "' (known: " + known + ")");
  }
  HANDEY_THROW_UNLESS(
      std::isfinite(request.time_limit_s) && request.time_limit_s > 0.0, "", "time_limit_s",
      "must be a positive number of seconds, got " + shortNumber(request.time_limit_s));
  HANDEY_THROW_UNLESS(std::isfinite(request.resolution) && request.resolution > 0.0, "",
                      "resolution", "must be positive, got " + shortNumber(request.resolution));
  HANDEY_THROW_UNLESS(std::isfinite(options.range) && options.range >= 0.0, "", "range",
                      "must be 0 (OMPL's default) or positive, got " + shortNumber(options.range));

  MotionResult result;
  result.planner = std::string("ompl:") + entry->name;
  const ArmModel& arm = world.arm();
  const int dof = arm.dof();
  Context context(world, request);
  bool cancelled_by_option = false;
  auto finish = [&](MotionStatus status, std::string reason) {
    result.status = status;
    StageStatus stage = status == MotionStatus::Solved ? StageStatus::Ok : StageStatus::NoSolution;
    if (status != MotionStatus::Solved) {
      if (request.stop.status() != StageStatus::Ok)
        stage = request.stop.status();
      else if (cancelled_by_option)
        stage = StageStatus::Cancelled;
    }
    result.stage.finish(stage, std::move(reason));
    addStats(result, context);
    result.stage.timing.total_ms = msSince(t0);
    return result;
  };

  std::string reason;
  if (!checkLimits(arm, request.start, "start", reason) ||
      !checkLimits(arm, request.goal, "goal", reason)) {
    return finish(MotionStatus::OutOfLimits, reason);
  }
  // Also the place where an unknown held part or ignored body throws, before OMPL runs.
  for (const bool at_start : {true, false}) {
    context.state_checks.fetch_add(1, std::memory_order_relaxed);
    const CollisionReport report = world.check(at_start ? request.start : request.goal,
                                               request.opening, request.held, context.state_query);
    if (!report.collision) continue;
    if (!report.pairs.empty()) result.colliding_pair = report.pairs.front();
    const std::string pair = result.colliding_pair.first + " / " + result.colliding_pair.second;
    return finish(at_start ? MotionStatus::StartInCollision : MotionStatus::GoalInCollision,
                  std::string(at_start ? "start" : "goal") + " in collision: " + pair);
  }
  if (options.try_direct && !context.segment(request.start, request.goal, false, false).collision) {
    result.path = {request.start, request.goal};
    result.stats.emplace_back("direct", 1.0);
    result.stats.emplace_back("waypoints", 2.0);
    return finish(MotionStatus::Solved, "");
  }

  // One space and one SpaceInformation per call: the validity checker is bound to this
  // request (opening, held part, ignored bodies).
  auto space = std::make_shared<JointSpace>(dof);
  ob::RealVectorBounds bounds(static_cast<unsigned>(dof));
  for (int i = 0; i < dof; ++i) {
    bounds.setLow(static_cast<unsigned>(i), arm.joints()[static_cast<size_t>(i)].lower);
    bounds.setHigh(static_cast<unsigned>(i), arm.joints()[static_cast<size_t>(i)].upper);
  }
  space->setBounds(bounds);
  space->setStateSamplerAllocator([&context](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSampler>(s, context.seeds.next(), context.samples);
  });
  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker(std::make_shared<ValidityChecker>(si, context, dof));
  si->setMotionValidator(std::make_shared<SegmentValidator>(si, context, dof));
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  {
    ob::State* start = si->allocState();
    ob::State* goal = si->allocState();
    fromVector(request.start, start);
    fromVector(request.goal, goal);
    pdef->setStartAndGoalStates(start, goal);
    si->freeState(start);
    si->freeState(goal);
  }
  // Any path satisfies the objective, so that the optimizing planners (RRTstar, PRM) return
  // their first solution instead of refining until the time limit.
  auto objective = std::make_shared<ob::PathLengthOptimizationObjective>(si);
  objective->setCostThreshold(ob::Cost(std::numeric_limits<double>::infinity()));
  pdef->setOptimizationObjective(objective);

  const std::uint32_t simplifier_seed = context.seeds.next();
  ob::PlannerPtr planner = entry->factory(si, context.seeds);
  if (options.range > 0.0 && planner->params().hasParam("range")) {
    std::ostringstream value;
    value.precision(17);
    value << options.range;
    planner->params().setParam("range", value.str());
  }
  planner->setProblemDefinition(pdef);
  planner->setup();

  const Clock::time_point deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(request.time_limit_s));
  // Evaluated by PRM's second thread too.
  std::atomic<bool> cancelled{false};
  const ob::PlannerTerminationCondition ptc([&] {
    if (options.cancelled && options.cancelled()) cancelled_by_option = cancelled = true;
    if (request.stop.stopNow()) cancelled = true;
    return cancelled.load() || Clock::now() >= deadline;
  });

  const Clock::time_point plan_t0 = Clock::now();
  result.stats.emplace_back("setup_ms",
                            std::chrono::duration<double, std::milli>(plan_t0 - t0).count());
  const ob::PlannerStatus status = planner->solve(ptc);
  result.stats.emplace_back("plan_ms", msSince(plan_t0));
  if (status != ob::PlannerStatus::EXACT_SOLUTION || !pdef->hasExactSolution()) {
    if (cancelled) {
      return finish(MotionStatus::NoPath, request.stop.status() == StageStatus::Timeout
                                              ? "the caller's deadline passed first"
                                              : "cancelled");
    }
    return finish(
        MotionStatus::NoPath,
        "no path found within " + shortNumber(request.time_limit_s) + " s by " + result.planner);
  }

  og::PathGeometric path(*pdef->getSolutionPath()->as<og::PathGeometric>());
  planner.reset();  // frees the trees before simplifying
  std::vector<Eigen::VectorXd> raw = toPath(path, request, dof);
  result.stats.emplace_back("waypoints_raw", static_cast<double>(raw.size()));

  const Clock::time_point simplify_t0 = Clock::now();
  bool simplified_ok = false;
  if (options.simplify && raw.size() > 2 && !ptc) {
    SeededSimplifier simplifier(si, simplifier_seed);
    simplifyPath(simplifier, path, ptc);
    result.path = toPath(path, request, dof);
    simplified_ok = pathFree(context, result.path);
  }
  if (!simplified_ok) {
    // The planner's own path: every segment passed the validator (lazy planners included, as
    // they validate the edges of the path they return).
    result.path = std::move(raw);
    if (!pathFree(context, result.path)) {
      result.path.clear();
      return finish(MotionStatus::NoPath, result.planner +
                                              " returned a path that fails the segment check at " +
                                              shortNumber(request.resolution) + " m");
    }
  }
  result.stats.emplace_back("simplify_ms", msSince(simplify_t0));
  result.stats.emplace_back("waypoints", static_cast<double>(result.path.size()));
  return finish(MotionStatus::Solved, "");
}

}  // namespace handey
