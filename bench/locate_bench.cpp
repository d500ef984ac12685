#include "bench/locate_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <utility>

#include "bench/ppf_baseline.hpp"
#include "core/collision/mesh_collision.hpp"
#include "core/common/error.hpp"
#include "core/geometry/placements.hpp"
#include "core/perception/localizer.hpp"
#include "core/perception/second_look.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

const char* const kBundledParts[] = {"part_a", "part_b",  "l_bracket",
                                     "wedge",  "t_block", "hex_prism"};

// Band targets stay a little inside the bands so that a layout near its target lands in it.
constexpr double kBandLow[kOcclusionBands] = {0.0, 0.2, 0.4};
constexpr double kBandHigh[kOcclusionBands] = {0.2, 0.4, 0.6};
constexpr double kTargetLow[kOcclusionBands] = {0.0, 0.22, 0.42};
constexpr double kTargetHigh[kOcclusionBands] = {0.18, 0.38, 0.58};

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
int uniformInt(std::mt19937_64& rng, int lo, int hi) {  // inclusive
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

Pose makePose(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation) {
  Pose pose = Pose::Identity();
  pose.linear() = rotation;
  pose.translation() = translation;
  return pose;
}

Eigen::Matrix3d rotZ(double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).matrix();
}

Eigen::AlignedBox3d worldBounds(const Polyhedron& geometry, const Pose& pose) {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : geometry.vertices()) box.extend(pose * v);
  return box;
}

bool inBand(double occlusion, int band) {
  if (band == kOcclusionBands - 1)
    return occlusion >= kBandLow[band] && occlusion <= kBandHigh[band];
  return occlusion >= kBandLow[band] && occlusion < kBandHigh[band];
}

RangeSimOptions exactOptions() {
  RangeSimOptions options;
  options.noise_sigma = 0.0;
  options.grazing_limit = kPi / 2;  // every ray that meets a surface counts
  return options;
}

SimMesh clutterMesh(const BenchClutter& c) { return SimMesh{c.geometry, c.pose, true}; }

}  // namespace

std::vector<BenchPart> loadBundledParts(const std::string& parts_dir) {
  std::vector<BenchPart> parts;
  for (const char* name : kBundledParts) {
    const std::string path = parts_dir + "/" + name + ".stl";
    auto model = std::make_shared<Polyhedron>(Polyhedron::loadMesh(path));
    model->requireClosed("benchmark part");
    parts.push_back({name, model});
  }
  return parts;
}

std::vector<StablePlacement> benchPlacements(const Polyhedron& model, double margin) {
  model.requireClosed("stable placements");
  std::vector<StablePlacement> placements;
  for (const Placement& p : placementsByHullFace(model, margin)) {
    StablePlacement placement;
    placement.rotation = downRotation(p);
    placement.lift = restingLift(model, placement.rotation);
    placement.hull_face = p.hull_face;
    placement.down = p.normal;
    placements.push_back(placement);
  }
  return placements;
}

OcclusionMeasure measureOcclusion(const CameraModel& camera, const SimMesh& part,
                                  const std::vector<SimMesh>& others) {
  HANDEY_THROW_UNLESS(part.geometry != nullptr, "", "part", "no geometry");
  const CameraModel crop = cropToSolids(camera, {part});
  const RangeSimOptions exact = exactOptions();
  const DepthMap alone = RangeFinderSim(std::vector<SimMesh>{part}).render(crop, exact);
  OcclusionMeasure measure;
  DepthMap fixed(crop), all(crop);
  if (!others.empty()) {
    const RangeFinderSim sim(others);
    RangeSimOptions without = exact;
    without.include_clutter = false;
    fixed = sim.render(crop, without);
    all = sim.render(crop, exact);
  }
  auto hides = [](float other, float depth) { return other > 0.0f && other < depth; };
  for (size_t i = 0; i < alone.data().size(); ++i) {
    const float d = alone.data()[i];
    if (d <= 0.0f || hides(fixed.data()[i], d)) continue;
    ++measure.pixels_alone;
    if (!hides(all.data()[i], d)) ++measure.pixels_visible;
  }
  if (measure.pixels_alone > 0) {
    measure.occlusion = 1.0 - static_cast<double>(measure.pixels_visible) / measure.pixels_alone;
  }
  return measure;
}

const char* toString(BenchClutter::Kind kind) {
  return kind == BenchClutter::Kind::Box ? "box" : "cylinder";
}
const char* toString(BenchClutter::Place place) {
  switch (place) {
    case BenchClutter::Place::Near:
      return "near";
    case BenchClutter::Place::Over:
      return "over";
    case BenchClutter::Place::Elsewhere:
      return "elsewhere";
  }
  return "?";
}

int occlusionBand(double occlusion) {
  for (int b = 0; b < kOcclusionBands - 1; ++b) {
    if (occlusion < kBandHigh[b]) return b;
  }
  return kOcclusionBands - 1;
}

const char* occlusionBandName(int band) {
  static const char* const kNames[kOcclusionBands] = {"0-20%", "20-40%", "40-60%"};
  return band >= 0 && band < kOcclusionBands ? kNames[band] : "?";
}

LocateBenchGenerator::LocateBenchGenerator(const Scene& base, std::vector<BenchPart> parts,
                                           const BenchGeneratorOptions& options)
    : parts_(std::move(parts)), options_(options) {
  HANDEY_THROW_UNLESS(!parts_.empty(), base.source, "parts", "no benchmark part given");
  v_area_ = base.v_area;
  HANDEY_THROW_UNLESS((v_area_.max.array() > v_area_.min.array()).all(), base.source, "v_area",
                      "the V-area is empty");
  HANDEY_THROW_UNLESS(options_.noise_min >= 0 && options_.noise_max >= options_.noise_min, "",
                      "noise", "need 0 <= noise_min <= noise_max");
  HANDEY_THROW_UNLESS(options_.attempts > 0, "", "attempts", "must be positive");
  camera_ = CameraModel::fromRangeFinder(base.range_finder);
  // The table: the highest obstacle top under the V-area's centre, not above its floor.
  const Eigen::Vector3d centre = v_area_.center();
  bool found_table = false;
  table_z_ = -std::numeric_limits<double>::infinity();
  for (const Body& body : base.bodies()) {
    if (body.role != BodyRole::Obstacle) continue;
    obstacles_.push_back({body.geometry, body.pose, false});
    const Eigen::AlignedBox3d box = worldBounds(*body.geometry, body.pose);
    if (centre.x() < box.min().x() || centre.x() > box.max().x() || centre.y() < box.min().y() ||
        centre.y() > box.max().y() || box.max().z() > v_area_.min.z() + 1e-3) {
      continue;
    }
    found_table = true;
    table_z_ = std::max(table_z_, box.max().z());
  }
  HANDEY_THROW_UNLESS(found_table, base.source, "v_area",
                      "no obstacle (table) under the V-area's centre to put the parts on");
  for (const BenchPart& part : parts_) {
    HANDEY_THROW_UNLESS(part.model != nullptr, "", "parts." + part.name, "no model");
    placements_.push_back(benchPlacements(*part.model));
    HANDEY_THROW_UNLESS(!placements_.back().empty(), part.model->source(), "parts." + part.name,
                        "no stable placement on a plane");
  }
}

std::vector<SimMesh> LocateBenchGenerator::meshes(const BenchScene& scene) const {
  std::vector<SimMesh> all = obstacles_;
  all.push_back({parts_[scene.part].model, scene.truth, false});
  for (const BenchClutter& c : scene.clutter) all.push_back(clutterMesh(c));
  return all;
}

DepthMap LocateBenchGenerator::render(const BenchScene& scene) const { return render(scene, {}); }

DepthMap LocateBenchGenerator::render(const BenchScene& scene,
                                      const std::vector<SimMesh>& extra) const {
  RangeSimOptions options;
  options.seed = scene.render_seed;
  options.noise_sigma = scene.noise_sigma;
  std::vector<SimMesh> world = meshes(scene);
  world.insert(world.end(), extra.begin(), extra.end());
  return RangeFinderSim(world, scene.noise_sigma).render(camera_, options);
}

LocateOptions LocateBenchGenerator::locateOptions(const BenchScene& scene, bool resting) const {
  LocateOptions options;
  options.use_region = true;
  options.resting_on_support = resting;
  options.region = {v_area_.min, v_area_.max};
  options.noise_sigma = scene.noise_sigma;
  return options;
}

DepthMap LocateBenchGenerator::renderExact(const BenchScene& scene, const Pose& part_pose) const {
  BenchScene moved = scene;
  moved.truth = part_pose;
  RangeSimOptions options;
  options.noise_sigma = 0.0;
  return RangeFinderSim(meshes(moved), 0.0).render(camera_, options);
}

std::vector<BenchScene> LocateBenchGenerator::generate(int first, int count) const {
  std::vector<BenchScene> scenes;
  scenes.reserve(static_cast<size_t>(std::max(0, count)));
  for (int i = 0; i < count; ++i) scenes.push_back(generate(first + i));
  return scenes;
}

BenchScene LocateBenchGenerator::generate(int index) const {
  std::seed_seq seq{static_cast<uint32_t>(options_.seed),
                    static_cast<uint32_t>(options_.seed >> 32), static_cast<uint32_t>(index),
                    0x6c6f6361u};
  std::mt19937_64 rng(seq);

  BenchScene scene;
  scene.index = index;
  scene.target_band = index % kOcclusionBands;
  scene.part = (index / kOcclusionBands) % static_cast<int>(parts_.size());
  scene.part_name = parts_[scene.part].name;
  const Polyhedron& model = *parts_[scene.part].model;
  scene.render_seed = rng();
  scene.noise_sigma = uniform(rng, options_.noise_min, options_.noise_max);
  scene.target_occlusion =
      uniform(rng, kTargetLow[scene.target_band],
              std::min(kTargetHigh[scene.target_band], options_.max_occlusion - 0.02));

  // The part: a stable placement, a yaw, and a spot where its footprint is inside the V-area.
  const auto& placements = placements_[scene.part];
  scene.placement = uniformInt(rng, 0, static_cast<int>(placements.size()) - 1);
  scene.yaw = uniform(rng, -kPi, kPi);
  const StablePlacement& placement = placements[scene.placement];
  const Eigen::Matrix3d rotation = rotZ(scene.yaw) * placement.rotation;
  const Eigen::AlignedBox3d local = worldBounds(model, makePose(rotation, Eigen::Vector3d::Zero()));
  const double x_lo = v_area_.min.x() - local.min().x(), x_hi = v_area_.max.x() - local.max().x();
  const double y_lo = v_area_.min.y() - local.min().y(), y_hi = v_area_.max.y() - local.max().y();
  HANDEY_THROW_UNLESS(x_lo <= x_hi && y_lo <= y_hi, "", "v_area",
                      "part " + scene.part_name + " does not fit in the V-area");
  scene.truth =
      makePose(rotation, Eigen::Vector3d(uniform(rng, x_lo, x_hi), uniform(rng, y_lo, y_hi),
                                         table_z_ + placement.lift));

  const Eigen::AlignedBox3d part_box = worldBounds(model, scene.truth);
  const Eigen::Vector2d part_centre = part_box.center().head<2>();
  double part_radius = 0.0;
  for (const Eigen::Vector3d& v : model.vertices()) {
    part_radius = std::max(part_radius, ((scene.truth * v).head<2>() - part_centre).norm());
  }
  const double part_top = part_box.max().z();
  const CollisionMesh part_collision(parts_[scene.part].model);
  const SimMesh part_mesh{parts_[scene.part].model, scene.truth, false};

  auto collidesWithPart = [&](const BenchClutter& c) {
    return part_collision.collides(scene.truth, CollisionMesh(c.geometry), c.pose);
  };
  auto measure = [&](const std::vector<BenchClutter>& clutter) {
    std::vector<SimMesh> others = obstacles_;
    for (const BenchClutter& c : clutter) others.push_back(clutterMesh(c));
    return measureOcclusion(camera_, part_mesh, others);
  };

  // A solid standing on the table with its footprint centred at xy (radius: its bounding circle).
  struct Standing {
    BenchClutter clutter;
    Eigen::Vector2d xy;
    double radius;
  };
  auto standing = [&](BenchClutter::Place place) {
    BenchClutter c;
    c.place = place;
    const double height = uniform(rng, 0.02, 0.14);
    const double yaw = uniform(rng, -kPi, kPi);
    double radius = 0.0;
    if (uniform(rng, 0.0, 1.0) < 0.6) {
      c.kind = BenchClutter::Kind::Box;
      c.size = Eigen::Vector3d(uniform(rng, 0.02, 0.07), uniform(rng, 0.02, 0.07), height);
      c.geometry = std::make_shared<Polyhedron>(Polyhedron::box(c.size));
      radius = 0.5 * c.size.head<2>().norm();
    } else {
      c.kind = BenchClutter::Kind::Cylinder;
      radius = uniform(rng, 0.01, 0.035);
      c.size = Eigen::Vector3d(2 * radius, 2 * radius, height);
      c.geometry = std::make_shared<Polyhedron>(Polyhedron::cylinder(radius, height));
    }
    c.pose = makePose(rotZ(yaw), Eigen::Vector3d(0, 0, table_z_ + 0.5 * height));
    return Standing{c, Eigen::Vector2d::Zero(), radius};
  };
  auto placeStanding = [&](Standing& s, const Eigen::Vector2d& xy) {
    s.xy = xy;
    s.clutter.pose.translation().head<2>() = xy;
  };
  auto overlapsStanding = [](const Standing& s, const std::vector<Standing>& placed) {
    for (const Standing& o : placed) {
      if ((s.xy - o.xy).norm() < s.radius + o.radius + 0.002) return true;
    }
    return false;
  };

  // A plank resting on the part's top or a bar floating above it, crossing the part at
  // offset `s` (perpendicular to its length) from the part's centre.
  struct Over {
    BenchClutter clutter;
    Eigen::Vector2d along, across, centre;
    double reach;  // offsets beyond +-reach cannot hide the part
  };
  auto over = [&]() {
    Over o;
    BenchClutter& c = o.clutter;
    c.place = BenchClutter::Place::Over;
    const bool resting = uniform(rng, 0.0, 1.0) < 0.5;
    const double yaw = uniform(rng, -kPi, kPi);
    const double length = uniform(rng, 0.15, 0.3);
    const double bottom = part_top + (resting ? 2e-4 : uniform(rng, 0.01, 0.12));
    double half_width = 0.0;
    Eigen::Matrix3d rotation = rotZ(yaw);
    if (uniform(rng, 0.0, 1.0) < 0.7) {
      c.kind = BenchClutter::Kind::Box;
      c.size = Eigen::Vector3d(length, uniform(rng, 0.015, 0.06), uniform(rng, 0.006, 0.02));
      c.geometry = std::make_shared<Polyhedron>(Polyhedron::box(c.size));
      half_width = 0.5 * c.size.y();
      c.pose = makePose(rotation, Eigen::Vector3d(0, 0, bottom + 0.5 * c.size.z()));
    } else {
      c.kind = BenchClutter::Kind::Cylinder;
      const double radius = uniform(rng, 0.008, 0.03);
      c.size = Eigen::Vector3d(2 * radius, 2 * radius, length);
      c.geometry = std::make_shared<Polyhedron>(Polyhedron::cylinder(radius, length));
      half_width = radius;
      // Lying: the cylinder's axis (z) turned onto the plank's length direction (x after yaw).
      rotation = rotation * Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()).matrix();
      c.pose = makePose(rotation, Eigen::Vector3d(0, 0, bottom + radius));
    }
    o.along = Eigen::Vector2d(std::cos(yaw), std::sin(yaw));
    o.across = Eigen::Vector2d(-std::sin(yaw), std::cos(yaw));
    o.centre = part_centre + uniform(rng, -0.03, 0.03) * o.along;
    // Parallax of a raised bar (camera about 1 m up) shifts its shadow by a few centimetres.
    o.reach = part_radius + half_width + 0.05;
    return o;
  };
  auto placeOver = [](Over& o, double s) {
    o.clutter.pose.translation().head<2>() = o.centre + s * o.across;
  };

  const int band = scene.target_band;
  double best_gap = std::numeric_limits<double>::infinity();
  for (int attempt = 0; attempt < options_.attempts; ++attempt) {
    std::vector<Standing> placed;
    // A few unrelated objects elsewhere in the V-area, well away from the part.
    const int elsewhere = uniformInt(rng, 1, 3);
    for (int k = 0, tries = 0; k < elsewhere && tries < 50; ++tries) {
      Standing s = standing(BenchClutter::Place::Elsewhere);
      placeStanding(s, Eigen::Vector2d(uniform(rng, v_area_.min.x(), v_area_.max.x()),
                                       uniform(rng, v_area_.min.y(), v_area_.max.y())));
      if ((s.xy - part_centre).norm() < part_radius + s.radius + 0.04) continue;
      if (overlapsStanding(s, placed)) continue;
      placed.push_back(s);
      ++k;
    }
    // Objects standing beside the part (a tall one between it and the sensor hides a strip).
    const int near = uniformInt(rng, 0, 3);
    for (int k = 0, tries = 0; k < near && tries < 50; ++tries) {
      Standing s = standing(BenchClutter::Place::Near);
      const double angle = uniform(rng, -kPi, kPi);
      const double distance = part_radius + s.radius + uniform(rng, 0.002, 0.03);
      placeStanding(s, part_centre + distance * Eigen::Vector2d(std::cos(angle), std::sin(angle)));
      if (overlapsStanding(s, placed) || collidesWithPart(s.clutter)) continue;
      placed.push_back(s);
      ++k;
    }
    std::vector<BenchClutter> clutter;
    for (const Standing& s : placed) clutter.push_back(s.clutter);
    OcclusionMeasure measured = measure(clutter);

    // Something across or above the part, slid sideways until it hides about the target.
    if (scene.target_occlusion > measured.occlusion + 0.02) {
      Over o = over();
      // Standing objects in the plank's way are left out (nothing floats through a box).
      auto layout = [&](double s) {
        placeOver(o, s);
        std::vector<BenchClutter> with;
        const CollisionMesh over_mesh(o.clutter.geometry);
        for (const BenchClutter& c : clutter) {
          if (!over_mesh.collides(o.clutter.pose, CollisionMesh(c.geometry), c.pose))
            with.push_back(c);
        }
        with.push_back(o.clutter);
        return with;
      };
      // Coarse scan for the offset that hides most, then bisection on one flank towards the
      // target (the hidden fraction falls off monotonically as the bar slides off the part).
      constexpr int kScan = 13;
      double best_s = 0.0, best_occ = -1.0;
      for (int k = 0; k < kScan; ++k) {
        const double s = -o.reach + 2.0 * o.reach * k / (kScan - 1);
        const double occ = measure(layout(s)).occlusion;
        if (occ > best_occ) best_occ = occ, best_s = s;
      }
      if (best_occ < scene.target_occlusion) continue;  // too narrow: another layout
      const double side = uniform(rng, 0.0, 1.0) < 0.5 ? -1.0 : 1.0;
      double lo = best_s, hi = side > 0 ? o.reach : -o.reach;  // occ(lo) >= target > occ(hi)?
      for (int k = 0; k < 14; ++k) {
        const double mid = 0.5 * (lo + hi);
        const double occ = measure(layout(mid)).occlusion;
        if (std::abs(occ - scene.target_occlusion) < 0.005) {
          lo = hi = mid;
          break;
        }
        (occ > scene.target_occlusion ? lo : hi) = mid;
      }
      clutter = layout(lo);
      measured = measure(clutter);
    }
    bool clean = true;
    for (const BenchClutter& c : clutter) clean = clean && !collidesWithPart(c);
    if (!clean || measured.pixels_alone == 0) continue;
    const double gap = std::abs(measured.occlusion - scene.target_occlusion) +
                       (inBand(measured.occlusion, band) ? 0.0 : 1.0) +
                       (measured.occlusion <= options_.max_occlusion ? 0.0 : 2.0);
    if (gap < best_gap) {
      best_gap = gap;
      scene.clutter = clutter;
      scene.occlusion = measured;
    }
    if (gap < 0.03) break;
  }
  if (!std::isfinite(best_gap)) scene.occlusion = measure({});  // no clean layout: no clutter
  return scene;
}

bool withinTolerance(const Pose& truth, const Pose& estimate, const std::vector<Pose>& symmetries,
                     const LocateBenchOptions& options, double* translation_error,
                     double* rotation_error) {
  const PoseError error = symmetricPoseError(truth, estimate, symmetries);
  if (translation_error) *translation_error = error.translation;
  if (rotation_error) *rotation_error = error.rotation;
  return error.translation <= options.max_translation_error &&
         error.rotation <= options.max_rotation_error;
}

MethodSummary summarize(const std::vector<BenchSceneResult>& results,
                        MethodOutcome BenchSceneResult::*pick) {
  MethodSummary summary;
  summary.by_band.resize(kOcclusionBands);
  for (int b = 0; b < kOcclusionBands; ++b) summary.by_band[b].band = b;
  std::vector<double> times;
  for (const BenchSceneResult& r : results) {
    const MethodOutcome& m = r.*pick;
    if (!m.ran) continue;
    BandSummary& band = summary.by_band[occlusionBand(r.scene.occlusion.occlusion)];
    ++summary.scenes;
    ++band.scenes;
    if (m.success) ++summary.successes, ++band.successes;
    if (!m.success && m.indistinguishable) ++summary.indistinguishable, ++band.indistinguishable;
    if (!m.success && m.truth_among_alternatives) {
      ++summary.truth_among_alternatives;
      if (m.indistinguishable) ++summary.indistinguishable_and_flagged;
    }
    times.push_back(m.time_ms);
  }
  auto rate = [](int ok, int n) { return n > 0 ? static_cast<double>(ok) / n : 0.0; };
  summary.success_rate = rate(summary.successes, summary.scenes);
  summary.success_or_indistinguishable_rate =
      rate(summary.successes + summary.indistinguishable, summary.scenes);
  for (BandSummary& band : summary.by_band) band.success_rate = rate(band.successes, band.scenes);
  if (!times.empty()) {
    std::sort(times.begin(), times.end());
    const size_t n = times.size();
    summary.median_ms = n % 2 ? times[n / 2] : 0.5 * (times[n / 2 - 1] + times[n / 2]);
    // Nearest rank.
    summary.p90_ms = times[std::min(n - 1, static_cast<size_t>(std::ceil(0.9 * n)) - 1)];
  }
  return summary;
}

namespace {

// The part lifted and turned before the range finder (the arm's part: the rigid motion is the
// same whatever the true pose, for a grasp on what the candidates share), a map of the world
// with the part there, the candidates compared in it; again with those left, at most
// options.max_looks times. Looks that do not settle the question leave the first answer
// among those left.
void takeSecondLook(const LocateBenchGenerator& generator, const Localizer& localizer,
                    const Gripper& gripper, const IkSolverPtr& ik, const Pose& mount_inverse,
                    const std::vector<Pose>& candidates, const DepthMap& first,
                    const SearchRegion& region, const LocateBenchOptions& options,
                    BenchSceneResult* result) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  double acquisition_ms = 0.0;  // the simulated sensor's, not ours
  SecondLookOutcome& look = result->second_look;
  look.candidates = static_cast<int>(candidates.size());
  SecondLookOptions plan_options;
  plan_options.show_point = showPointAbove(first, region, options.show_clearance);
  plan_options.symmetries = localizer.symmetries();
  // The gripper holds the part as the first answer has it (the candidates share what the map
  // saw of it); it moves with the part and hides some of it in each look.
  const GripperHold hold = gripperHolding(gripper, localizer.model(), candidates.front());
  plan_options.held = hold.solids;
  look.held = hold.ok;
  // The arm must reach the gripper where each turn shows the part (its tool link at the turned
  // gripper frame times the mount's inverse).
  if (hold.ok && ik) {
    plan_options.feasible = [&](const Pose& motion) {
      return ik->solve(motion * hold.gripper * mount_inverse).ok();
    };
  }
  ResolveOptions resolve;
  resolve.noise_sigma = result->scene.noise_sigma;
  int looks = 0;
  const LookSequence sequence = lookAgain(
      localizer, candidates, generator.camera(), plan_options, resolve, options.max_looks,
      [&](const Pose& motion) {
        const auto acquire_start = Clock::now();
        BenchScene shown = result->scene;
        shown.truth = motion * result->scene.truth;
        shown.render_seed = result->scene.render_seed ^ (0x5ec0d1007ULL + 7919ULL * looks++);
        DepthMap map = generator.render(shown, movedBy(plan_options.held, motion));
        acquisition_ms +=
            std::chrono::duration<double, std::milli>(Clock::now() - acquire_start).count();
        return map;
      });
  look.looks = sequence.looks;
  look.turns_unreachable = sequence.turns_infeasible;
  look.turns = sequence.turns;
  look.settled = sequence.settled;
  look.answer = sequence.answer;
  look.remaining = static_cast<int>(sequence.remaining.size());
  look.time_ms =
      std::chrono::duration<double, std::milli>(Clock::now() - start).count() - acquisition_ms;
  MethodOutcome& two = result->two_looks;
  two.time_ms = result->ours.time_ms + look.time_ms;
  if (sequence.answer != 0) {
    two.success =
        withinTolerance(result->scene.truth, candidates[sequence.answer], localizer.symmetries(),
                        options, &two.translation_error, &two.rotation_error);
    two.view_difference = -1;
    two.indistinguishable = false;
  }
  two.truth_among_alternatives = false;
  if (!two.success) {
    for (int k : sequence.remaining) {
      if (k != sequence.answer &&
          withinTolerance(result->scene.truth, candidates[k], localizer.symmetries(), options)) {
        two.truth_among_alternatives = true;
      }
    }
  }
}

}  // namespace

LocateBenchReport runLocateBench(const Scene& base, const std::vector<BenchPart>& parts,
                                 const LocateBenchOptions& options,
                                 const std::function<void(const std::string&)>& progress) {
  HANDEY_THROW_UNLESS(options.count >= 0, "", "--count", "must be >= 0");
  HANDEY_THROW_UNLESS(options.ppf_count >= 0, "", "--ppf-count", "must be >= 0");
  using Clock = std::chrono::steady_clock;
  auto ms_since = [](Clock::time_point start) {
    return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  };
  LocateBenchReport report;
  report.options = options;
  const LocateBenchGenerator generator(base, parts, options.generator);
  const Gripper gripper(base.gripper);
  // The arm that would show the part in a second look (kinematics only).
  IkSolverPtr ik;
  if (options.second_look && !base.robot.urdf.empty())
    ik = IkSolver::create(loadSceneArm(base, false));
  const Pose mount_inverse = base.gripper.mount_pose.inverse();

  std::map<int, std::unique_ptr<Localizer>> localizers;
  std::map<int, std::unique_ptr<PpfBaseline>> ppf;
  auto localizer = [&](int part) -> const Localizer& {
    auto& slot = localizers[part];
    if (!slot) slot = std::make_unique<Localizer>(parts[part].model);
    return *slot;
  };

  double generation_ms = 0.0;
  for (int i = 0; i < options.count; ++i) {
    BenchSceneResult result;
    auto start = Clock::now();
    result.scene = generator.generate(i);
    const DepthMap map = generator.render(result.scene);
    generation_ms += ms_since(start);
    const Localizer& loc = localizer(result.scene.part);

    MethodOutcome& ours = result.ours;
    ours.ran = true;
    std::vector<Pose> located_poses;  // the answer, then its alternatives
    const LocateOptions o = generator.locateOptions(result.scene, options.resting_on_support);
    try {
      start = Clock::now();
      const LocateReport located = loc.locate(map, o);
      ours.time_ms = ms_since(start);
      ours.found = located.found;
      ours.score = located.found ? located.best.score : located.best_score_seen;
      ours.reason = located.stage.reason;
      ours.truth_score =
          loc.verify(map, located.segments, map.camera().pose.inverse() * result.scene.truth, o)
              .score;
      ours.alternatives = static_cast<int>(located.alternatives.size());
      if (located.found) {
        located_poses = lookCandidates(located);
        for (const PoseHypothesis& alt : located.alternatives) {
          if (withinTolerance(result.scene.truth, alt.model_in_world, loc.symmetries(), options)) {
            ours.truth_among_alternatives = true;
          }
        }
        ours.success =
            withinTolerance(result.scene.truth, located.best.model_in_world, loc.symmetries(),
                            options, &ours.translation_error, &ours.rotation_error);
        if (!ours.success) {
          ours.view_difference =
              viewDifference(generator.renderExact(result.scene, result.scene.truth),
                             generator.renderExact(result.scene, located.best.model_in_world));
          ours.indistinguishable = ours.view_difference <= options.indistinguishable_pixels;
        }
      }
    } catch (const std::exception& e) {
      ours.time_ms = ms_since(start);
      ours.reason = std::string("error: ") + e.what();
    }

    result.two_looks = ours;
    if (options.second_look && ours.found && ours.alternatives > 0) {
      takeSecondLook(generator, loc, gripper, ik, mount_inverse, located_poses, map, o.region,
                     options, &result);
      if (result.second_look.looks > 0) {
        ++report.second_looks;
        if (result.second_look.settled) ++report.second_looks_decisive;
      }
    }

    if (i < options.ppf_count) {
      auto& detector = ppf[result.scene.part];
      if (!detector) {
        if (progress) progress("training PPF for " + parts[result.scene.part].name + "...");
        detector = std::make_unique<PpfBaseline>(parts[result.scene.part].model);
        report.ppf_training_s.emplace_back(parts[result.scene.part].name,
                                           detector->trainingSeconds());
        report.ppf_model_points.emplace_back(parts[result.scene.part].name,
                                             detector->modelPoints());
        report.ppf_settings = detector->settings();
        if (progress) {
          std::ostringstream line;
          line << "  trained in " << detector->trainingSeconds() << " s, "
               << detector->modelPoints() << " model points";
          progress(line.str());
        }
      }
      MethodOutcome& p = result.ppf;
      p.ran = true;
      try {
        const SearchRegion region{generator.vArea().min, generator.vArea().max};
        const PpfResult found = detector->locate(map, &region);
        p.time_ms = found.time_ms;
        p.found = found.found;
        p.score = found.votes;
        p.reason = found.reason;
        if (found.found) {
          p.success = withinTolerance(result.scene.truth, found.model_in_world, loc.symmetries(),
                                      options, &p.translation_error, &p.rotation_error);
        }
      } catch (const std::exception& e) {
        p.reason = std::string("error: ") + e.what();
      }
    }
    if (progress) {
      std::ostringstream line;
      line.precision(3);
      line << "scene " << i << " " << result.scene.part_name << " occlusion "
           << 100.0 * result.scene.occlusion.occlusion << "% noise "
           << 1000.0 * result.scene.noise_sigma << " mm: ours "
           << (ours.success ? "ok" : (ours.found ? "wrong" : "not found")) << " " << ours.time_ms
           << " ms";
      if (result.ppf.ran) {
        line << ", ppf " << (result.ppf.success ? "ok" : (result.ppf.found ? "wrong" : "not found"))
             << " " << result.ppf.time_ms << " ms";
      }
      progress(line.str());
    }
    report.scenes.push_back(std::move(result));
  }
  report.generation_s = generation_ms / 1000.0;
  report.ours = summarize(report.scenes, &BenchSceneResult::ours);
  report.ppf = summarize(report.scenes, &BenchSceneResult::ppf);
  report.two_looks = summarize(report.scenes, &BenchSceneResult::two_looks);
  return report;
}

}  // namespace handey
