// handey-cli bench locate: the localization benchmark of generated scenes (bundled parts in
// the V-area, 0-60 % hidden by clutter, noise 0.5-2 mm), our localizer against OpenCV's PPF.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "app/cli/cli_internal.hpp"
#include "bench/locate_bench.hpp"
#include "bench/motion_bench.hpp"
#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

int wholeNumber(const Args& args, const std::string& key, int fallback, int max) {
  const double value = args.number(key, fallback);
  if (value < 0 || value > max || value != std::floor(value)) {
    throw InputError("", "--" + key,
                     "must be a whole number in [0, " + std::to_string(max) + "], got " +
                         args.get(key).value_or(""));
  }
  return static_cast<int>(value);
}

Json summaryJson(const MethodSummary& s) {
  Json bands = Json::array();
  for (const BandSummary& b : s.by_band) {
    bands.push_back({{"band", occlusionBandName(b.band)},
                     {"scenes", b.scenes},
                     {"successes", b.successes},
                     {"success_rate", b.success_rate},
                     {"indistinguishable_failures", b.indistinguishable}});
  }
  return {{"scenes", s.scenes},
          {"successes", s.successes},
          {"success_rate", s.success_rate},
          {"by_band", bands},
          {"median_ms", s.median_ms},
          {"p90_ms", s.p90_ms},
          {"indistinguishable_failures", s.indistinguishable},
          {"success_or_indistinguishable_rate", s.success_or_indistinguishable_rate},
          {"failures_with_truth_among_alternatives", s.truth_among_alternatives},
          {"indistinguishable_failures_flagged", s.indistinguishable_and_flagged}};
}

Json outcomeJson(const MethodOutcome& m) {
  Json j = {{"found", m.found}, {"success", m.success}, {"score", m.score}, {"time_ms", m.time_ms}};
  if (m.found) {
    j["translation_error_mm"] = 1000.0 * m.translation_error;
    j["rotation_error_deg"] = kRadToDeg * m.rotation_error;
  }
  if (!m.reason.empty()) j["reason"] = m.reason;
  return j;
}

std::string percent(double rate) { return fixed(100.0 * rate, 1) + "%"; }

void printTable(const LocateBenchReport& r, std::ostream& err) {
  err << "\nlocalization benchmark: " << r.scenes.size() << " scenes (seed "
      << r.options.generator.seed << "), success = within "
      << 1000.0 * r.options.max_translation_error << " mm and "
      << kRadToDeg * r.options.max_rotation_error << " deg\n";
  err << std::left << std::setw(10) << "band" << std::setw(22) << "ours (ok/scenes)"
      << "ppf (ok/scenes)\n";
  for (int b = 0; b < kOcclusionBands; ++b) {
    const BandSummary& o = r.ours.by_band[b];
    const BandSummary& p = r.ppf.by_band[b];
    std::ostringstream ours, ppf;
    ours << percent(o.success_rate) << " (" << o.successes << "/" << o.scenes << ")";
    ppf << percent(p.success_rate) << " (" << p.successes << "/" << p.scenes << ")";
    err << std::setw(10) << occlusionBandName(b) << std::setw(22) << ours.str() << ppf.str()
        << "\n";
  }
  std::ostringstream ours, ppf;
  ours << percent(r.ours.success_rate) << " (" << r.ours.successes << "/" << r.ours.scenes << ")";
  ppf << percent(r.ppf.success_rate) << " (" << r.ppf.successes << "/" << r.ppf.scenes << ")";
  err << std::setw(10) << "all" << std::setw(22) << ours.str() << ppf.str() << "\n";
  err << "ours: " << r.ours.indistinguishable
      << " failures render as the truth does (the map cannot tell them apart); successes plus "
         "those: "
      << percent(r.ours.success_or_indistinguishable_rate) << " (up to 40%: "
      << percent(static_cast<double>(r.ours.by_band[0].successes + r.ours.by_band[1].successes +
                                     r.ours.by_band[0].indistinguishable +
                                     r.ours.by_band[1].indistinguishable) /
                 std::max(1, r.ours.by_band[0].scenes + r.ours.by_band[1].scenes))
      << ")\n";
  err << "ours: " << r.ours.truth_among_alternatives
      << " failures have the truth among the alternatives reported beside the answer ("
      << r.ours.indistinguishable_and_flagged << " of the " << r.ours.indistinguishable
      << " that render as the truth)\n";
  if (r.options.second_look) {
    const MethodSummary& t = r.two_looks;
    err << "ours with second looks where the map left alternatives (taken in " << r.second_looks
        << " scenes, settled in " << r.second_looks_decisive << "): " << percent(t.success_rate)
        << " (" << t.successes << "/" << t.scenes << "); by band";
    for (const BandSummary& b : t.by_band) {
      err << " " << occlusionBandName(b.band) << " " << b.successes << "/" << b.scenes;
    }
    err << "; median " << t.median_ms << " ms, p90 " << t.p90_ms << " ms\n";
  }
  err << std::setw(10) << "median" << std::setw(22) << (std::to_string(r.ours.median_ms) + " ms")
      << r.ppf.median_ms << " ms\n";
  err << std::setw(10) << "p90" << std::setw(22) << (std::to_string(r.ours.p90_ms) + " ms")
      << r.ppf.p90_ms << " ms\n";
  for (const auto& [part, seconds] : r.ppf_training_s) {
    err << "PPF training " << part << ": " << seconds << " s\n";
  }
  if (!r.ppf_settings.empty()) err << "PPF settings: " << r.ppf_settings << "\n";
}

Outcome runBenchMotion(const Args& args, std::ostream& err);

Outcome runBenchLocate(const Args& args, std::ostream& err) {
  const std::string& scene_path = args.require("scene");
  LocateBenchOptions options;
  options.count = wholeNumber(args, "count", 200, 100000);
  options.ppf_count = std::min(wholeNumber(args, "ppf-count", 30, 100000), options.count);
  const double seed = args.number("seed", 1.0);
  if (seed < 0 || seed > 9.0e15 || seed != std::floor(seed)) {
    throw InputError("", "--seed", "must be a whole number >= 0");
  }
  options.generator.seed = static_cast<uint64_t>(seed);
  options.resting_on_support = !args.flag("free-pose");
  options.second_look = !args.flag("no-second-look");
  const Scene base = loadScene(scene_path);
  // The bundled parts live beside the scenes: <models>/scenes/X.scene.json -> <models>/parts.
  const std::filesystem::path parts_dir =
      std::filesystem::path(base.base_dir).parent_path() / "parts";
  const std::vector<BenchPart> parts = loadBundledParts(parts_dir.string());

  const LocateBenchReport r = runLocateBench(
      base, parts, options, [&err](const std::string& line) { err << line << "\n"; });
  printTable(r, err);

  Json ppf = summaryJson(r.ppf);
  Json training = Json::object();
  for (const auto& [part, seconds] : r.ppf_training_s) training[part] = seconds;
  ppf["training_s"] = training;
  Json model_points = Json::object();
  for (const auto& [part, n] : r.ppf_model_points) model_points[part] = n;
  ppf["model_points"] = model_points;
  ppf["settings"] = r.ppf_settings;

  Json per_scene = Json::array();
  for (const BenchSceneResult& s : r.scenes) {
    Json clutter = Json::array();
    for (const BenchClutter& c : s.scene.clutter) {
      clutter.push_back({{"kind", toString(c.kind)},
                         {"place", toString(c.place)},
                         {"size", toJson(c.size)},
                         {"pose", poseToJson(c.pose)}});
    }
    Json j = {{"index", s.scene.index},
              {"part", s.scene.part_name},
              {"truth", poseToJson(s.scene.truth)},
              {"placement", s.scene.placement},
              {"noise_sigma", s.scene.noise_sigma},
              {"render_seed", s.scene.render_seed},
              {"occlusion", s.scene.occlusion.occlusion},
              {"target_occlusion", s.scene.target_occlusion},
              {"band", occlusionBandName(occlusionBand(s.scene.occlusion.occlusion))},
              {"part_pixels", s.scene.occlusion.pixels_alone},
              {"part_pixels_visible", s.scene.occlusion.pixels_visible},
              {"clutter", clutter},
              {"ours", outcomeJson(s.ours)}};
    j["ours"]["truth_score"] = s.ours.truth_score;
    if (s.ours.view_difference >= 0) {
      j["ours"]["view_difference_px"] = s.ours.view_difference;
      j["ours"]["indistinguishable"] = s.ours.indistinguishable;
    }
    j["ours"]["alternatives"] = s.ours.alternatives;
    if (s.ours.found && !s.ours.success) {
      j["ours"]["truth_among_alternatives"] = s.ours.truth_among_alternatives;
    }
    if (s.ppf.ran) j["ppf"] = outcomeJson(s.ppf);
    if (s.second_look.candidates > 0) {
      const SecondLookOutcome& look = s.second_look;
      j["second_look"] = {{"candidates", look.candidates},
                          {"held_by_gripper", look.held},
                          {"turns_unreachable", look.turns_unreachable},
                          {"looks", look.looks},
                          {"turns", look.turns},
                          {"settled", look.settled},
                          {"remaining", look.remaining},
                          {"answer", look.answer},
                          {"time_ms", look.time_ms},
                          {"success", s.two_looks.success}};
    }
    per_scene.push_back(j);
  }
  Json targets = {
      {"success_rate_to_40", 0.98},
      {"success_rate_all", 0.90},
      {"points_above_ppf", 0.20},
      {"median_ms", 100.0},
  };
  auto upTo40 = [](const MethodSummary& m) {
    return (m.by_band[0].successes + m.by_band[1].successes) /
           std::max(1.0, static_cast<double>(m.by_band[0].scenes + m.by_band[1].scenes));
  };
  const double to40 = upTo40(r.ours);
  // The comparison with PPF is on the scenes both ran.
  int both = 0, ours_ok = 0;
  for (const BenchSceneResult& s : r.scenes) {
    if (!s.ppf.ran) continue;
    ++both;
    ours_ok += s.ours.success ? 1 : 0;
  }
  const double ours_on_ppf_scenes = both > 0 ? static_cast<double>(ours_ok) / both : 0.0;
  Json met = {{"success_rate_to_40", to40 >= 0.98},
              {"success_rate_all", r.ours.success_rate >= 0.90},
              {"median_ms", r.ours.scenes > 0 && r.ours.median_ms <= 100.0}};
  if (both > 0) met["points_above_ppf"] = ours_on_ppf_scenes - r.ppf.success_rate >= 0.20;
  targets["measured"] = {{"success_rate_to_40", to40},
                         {"success_rate_all", r.ours.success_rate},
                         {"ours_on_ppf_scenes", ours_on_ppf_scenes},
                         {"median_ms", r.ours.median_ms}};
  targets["met"] = met;
  if (options.second_look) {
    // The system's answer when a first map that left alternatives is followed by a second look.
    targets["measured_with_second_look"] = {{"success_rate_to_40", upTo40(r.two_looks)},
                                            {"success_rate_all", r.two_looks.success_rate},
                                            {"median_ms", r.two_looks.median_ms}};
    targets["met_with_second_look"] = {{"success_rate_to_40", upTo40(r.two_looks) >= 0.98},
                                       {"success_rate_all", r.two_looks.success_rate >= 0.90},
                                       {"median_ms", r.two_looks.median_ms <= 100.0}};
  }

  Json result = {{"scenes", static_cast<int>(r.scenes.size())},
                 {"seed", options.generator.seed},
                 {"success",
                  {{"max_translation_mm", 1000.0 * options.max_translation_error},
                   {"max_rotation_deg", kRadToDeg * options.max_rotation_error}}},
                 {"generation_s", r.generation_s},
                 {"ours", summaryJson(r.ours)},
                 {"ppf", ppf},
                 {"second_look",
                  {{"enabled", options.second_look},
                   {"show_clearance_m", options.show_clearance},
                   {"max_looks", options.max_looks},
                   {"scenes_looked_at", r.second_looks},
                   {"scenes_settled", r.second_looks_decisive},
                   {"with_second_look", summaryJson(r.two_looks)}}},
                 {"resting_on_support", options.resting_on_support},
                 {"targets", targets},
                 {"per_scene", per_scene}};
  if (auto out = args.get("out")) writeFileAtomically(*out, formatJson(result));
  return {result, 0};
}

Outcome runBenchMotion(const Args& args, std::ostream& err) {
  MotionBenchOptions options;
  options.time_limit_s = args.number("time-limit", 1.0);
  if (!(options.time_limit_s > 0.0) || !(options.time_limit_s <= 3600.0)) {
    throw InputError("", "--time-limit", "must be a positive number of seconds, at most 3600");
  }
  const double seed = args.number("seed", 1.0);
  if (seed < 0 || seed > 9.0e15 || seed != std::floor(seed)) {
    throw InputError("", "--seed", "must be a whole number >= 0");
  }
  options.seed = static_cast<std::uint64_t>(seed);
  // The planners compared, each through planMotion (same request checks, same final re-check
  // of the path, same collision world).
  std::vector<std::string> names{"handey", "ompl:RRTConnect"};
  if (auto list = args.get("planners")) {
    names.clear();
    std::stringstream in(*list);
    for (std::string name; std::getline(in, name, ',');) {
      if (name.empty()) continue;
      const std::vector<std::string> known = motionPlannerNames();
      if (std::find(known.begin(), known.end(), name) == known.end()) {
        throw InputError("", "--planners", "unknown planner '" + name + "'");
      }
      names.push_back(name);
    }
    if (names.empty()) throw InputError("", "--planners", "no planner named");
  }
  std::vector<NamedPlanner> planners;
  for (const std::string& name : names) {
    planners.push_back({name, [name](const CollisionWorld& world, const MotionRequest& request) {
                          MotionOptions motion;
                          motion.planner = name;
                          return planMotion(world, request, motion).result;
                        }});
  }
  auto progress = [&err](const std::string& line) { err << line << "\n"; };
  MotionBenchReport report;
  if (auto mbm = args.get("mbm")) {
    if (args.has("scene")) throw InputError("", "--scene", "give either --mbm or --scene");
    options.per_scenario = wholeNumber(args, "per-scenario", 0, 100000);
    if (auto list = args.get("scenarios")) {
      std::stringstream in(*list);
      for (std::string name; std::getline(in, name, ',');) {
        if (!name.empty()) options.scenarios.push_back(name);
      }
    }
    report = runMbmBench(*mbm, planners, options, progress);
  } else {
    const Scene scene = loadScene(args.require("scene"));
    const CollisionWorld world = makeCollisionWorld(scene);
    const int count = wholeNumber(args, "count", 100, 100000);
    const bool held = args.flag("held");
    const std::vector<MotionRequest> queries =
        workcellQueries(scene, world, count, options.seed, held);
    report = runMotionQueries(held ? "workcell_held" : "workcell", world, queries, planners,
                              options, progress);
  }
  err << motionBenchTable(report);
  return {Json::parse(motionBenchJson(report, args.flag("per-trial"))), 0};
}

}  // namespace

Outcome runBench(const Args& args, std::ostream& err) {
  const std::string sub = args.get("subcommand").value_or("locate");
  if (sub == "motion") return runBenchMotion(args, err);
  if (sub == "plan") return runBenchPlan(args, err);
  return runBenchLocate(args, err);
}

}  // namespace handey::cli
