#include "core/task/plan.hpp"

#include <cmath>
#include <cstdio>

#include "core/common/atomic_file.hpp"
#include "core/common/digest.hpp"
#include "core/common/error.hpp"
#include "core/common/json_internal.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"
#include "core/world/scene_digest.hpp"

namespace handey {
namespace {

constexpr const char* kFormat = "handey-plan/1";
constexpr int kJoints = 6;

// A pose for the file ({"xyz", "rpy"}), or for the digest: the 3 x 4 matrix, which reading
// the file back reproduces to rounding (roll-pitch-yaw angles may jump by 2 pi).
Json poseOut(const Pose& pose, bool canonical) {
  if (!canonical) return handey::poseToJson(pose);
  Json m = Json::array();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) m.push_back(pose.matrix()(r, c));
  }
  return m;
}

const char* const kKindNames[] = {"sense", "move", "open", "close", "affix", "unfix"};
const char* const kContactEndNames[] = {"either", "first", "last", "none"};

PlanOp::Kind kindFromString(const JsonCursor& c) {
  const std::string text = c.string();
  for (int k = 0; k < 6; ++k) {
    if (text == kKindNames[k]) return static_cast<PlanOp::Kind>(k);
  }
  c.fail("unknown op '" + text + "' (sense, move, open, close, affix, unfix)");
}

Json opJson(const PlanOp& op, bool canonical) {
  const auto poseToJson = [canonical](const Pose& p) { return poseOut(p, canonical); };
  Json j = Json::object();
  j["op"] = toString(op.kind);
  j["task_step"] = op.task_step;
  if (!op.purpose.empty()) j["purpose"] = op.purpose;
  if (!op.part.empty()) j["part"] = op.part;
  switch (op.kind) {
    case PlanOp::Kind::Move: {
      Json path = Json::array();
      for (const Eigen::VectorXd& q : op.path) path.push_back(toJson(q));
      j["path"] = path;
      j["times"] = op.times;
      j["planner"] = op.planner;
      j["opening"] = op.opening;
      if (!op.part.empty()) j["held_in_tool"] = poseToJson(op.held_in_tool);
      if (!op.contacts.empty()) j["contacts"] = op.contacts;
      if (op.contact_end != PlanOp::ContactEnd::Either) {
        j["contact_end"] = kContactEndNames[static_cast<int>(op.contact_end)];
      }
      break;
    }
    case PlanOp::Kind::Open:
    case PlanOp::Kind::Close:
      j["opening"] = op.opening;
      break;
    case PlanOp::Kind::Affix:
      j["held_in_tool"] = poseToJson(op.held_in_tool);
      break;
    case PlanOp::Kind::Unfix:
    case PlanOp::Kind::Sense:
      j["pose"] = poseToJson(op.pose);
      if (op.kind == PlanOp::Kind::Sense) j["score"] = op.score;
      break;
  }
  return j;
}

PlanOp parseOp(const JsonCursor& c) {
  c.expectKeys({"op", "task_step", "purpose", "part", "path", "times", "planner", "opening",
                "held_in_tool", "contacts", "contact_end", "pose", "score"});
  PlanOp op;
  op.kind = kindFromString(c.require("op"));
  op.task_step = c.require("task_step").integer();
  if (auto p = c.optional("purpose")) op.purpose = p->string();
  if (auto p = c.optional("part")) op.part = p->nonEmptyString();
  const auto need = [&](const char* key) { return c.require(key); };
  switch (op.kind) {
    case PlanOp::Kind::Move: {
      const JsonCursor path = need("path");
      for (const JsonCursor& q : path.elements()) {
        const std::vector<double> v = q.numbers(kJoints);
        op.path.push_back(Eigen::Map<const Eigen::VectorXd>(v.data(), kJoints));
      }
      if (op.path.size() < 2) path.fail("a move needs at least 2 waypoints");
      const JsonCursor times = need("times");
      op.times = times.numbers(op.path.size());
      for (size_t k = 1; k < op.times.size(); ++k) {
        if (op.times[k] < op.times[k - 1]) times.at(k).fail("times must not decrease");
      }
      op.planner = need("planner").string();
      op.opening = need("opening").nonNegative();
      if (!op.part.empty()) op.held_in_tool = need("held_in_tool").pose();
      if (auto contacts = c.optional("contacts")) {
        for (const JsonCursor& b : contacts->elements()) op.contacts.push_back(b.nonEmptyString());
      }
      if (auto end = c.optional("contact_end")) {
        const std::string text = end->string();
        bool known = false;
        for (int k = 0; k < 4; ++k) {
          if (text == kContactEndNames[k]) {
            op.contact_end = static_cast<PlanOp::ContactEnd>(k);
            known = true;
          }
        }
        if (!known) end->fail("expected \"first\", \"last\", \"none\" or \"either\"");
      }
      break;
    }
    case PlanOp::Kind::Open:
    case PlanOp::Kind::Close:
      op.opening = need("opening").nonNegative();
      break;
    case PlanOp::Kind::Affix:
      if (op.part.empty()) need("part");
      op.held_in_tool = need("held_in_tool").pose();
      break;
    case PlanOp::Kind::Unfix:
    case PlanOp::Kind::Sense:
      if (op.part.empty()) need("part");
      op.pose = need("pose").pose();
      if (op.kind == PlanOp::Kind::Sense) {
        if (auto s = c.optional("score")) op.score = s->number();
      }
      break;
  }
  return op;
}

Json sensedJson(const SensedOccupancy& sensed) {
  Json boxes = Json::array();
  for (const auto& b : sensed.boxes) {
    boxes.push_back(Json::array({b[0], b[1], b[2], b[3], b[4], b[5]}));
  }
  Json j = {{"source", sensed.source},
            {"policy", sensed.policy},
            {"cell", sensed.cell},
            {"padding", sensed.padding},
            {"clutter_pixels", sensed.clutter_pixels},
            {"unseen_columns", sensed.unseen_columns},
            {"boxes", boxes}};
  if (!sensed.note.empty()) j["note"] = sensed.note;
  return j;
}

SensedOccupancy parseSensed(const JsonCursor& c) {
  c.expectKeys(
      {"source", "policy", "note", "cell", "padding", "clutter_pixels", "unseen_columns", "boxes"});
  SensedOccupancy s;
  s.source = c.require("source").string();
  s.policy = c.require("policy").string();
  if (auto n = c.optional("note")) s.note = n->string();
  s.cell = c.require("cell").nonNegative();
  s.padding = c.require("padding").nonNegative();
  s.clutter_pixels = c.require("clutter_pixels").integer();
  s.unseen_columns = c.require("unseen_columns").integer();
  for (const JsonCursor& b : c.require("boxes").elements()) {
    const std::vector<double> v = b.numbers(6);
    for (int a = 0; a < 3; ++a) {
      if (!(v[static_cast<size_t>(a + 3)] > v[static_cast<size_t>(a)])) {
        b.fail("a box is [min x, min y, min z, max x, max y, max z] with each max above its min");
      }
    }
    s.boxes.push_back(SensedOccupancy::box({v[0], v[1], v[2]}, {v[3], v[4], v[5]}));
  }
  return s;
}

Json planJson(const Plan& plan, bool with_timings) {
  const bool canonical = !with_timings;
  const auto poseToJson = [canonical](const Pose& p) { return poseOut(p, canonical); };
  Json j = Json::object();
  j["format"] = kFormat;
  j["status"] = toString(plan.status);
  j["scene"] = plan.scene;
  j["task"] = plan.task;
  j["scene_fingerprint"] = plan.scene_fingerprint;
  if (!plan.task_fingerprint.empty()) j["task_fingerprint"] = plan.task_fingerprint;
  j["seed"] = plan.seed;
  if (plan.status == Plan::Status::Failed) {
    Json rejected = Json::array();
    for (const Rejection& r : plan.rejected) {
      rejected.push_back({{"stage", r.stage}, {"candidate", r.candidate}, {"reason", r.reason}});
    }
    j["failure"] = {
        {"stage", plan.failed_stage}, {"reason", plan.failure_reason}, {"rejected", rejected}};
  }
  Json steps = Json::array();
  for (const PlannedStep& s : plan.task_steps) {
    steps.push_back(
        {{"index", s.index},
         {"part", s.part},
         {"on", s.on},
         {"final_pose", poseToJson(s.final_pose)},
         {"located_pose", poseToJson(s.located_pose)},
         {"located_score", s.located_score},
         {"located_alternatives", s.located_alternatives},
         {"grasp", {{"index", s.grasp}, {"theta", s.grasp_theta}}},
         {"regrasps", s.regrasps},
         {"cost", {{"duration_s", s.cost_duration}, {"min_clearance", s.cost_clearance}}}});
    if (!s.located_note.empty()) steps.back()["located_note"] = s.located_note;
    if (s.sensed) steps.back()["sensed"] = sensedJson(*s.sensed);
  }
  // The first step's decisions at the top level too (ARCHITECTURE.md's keys).
  if (!plan.task_steps.empty()) {
    const PlannedStep& first = plan.task_steps.front();
    j["final_pose"] = poseToJson(first.final_pose);
    j["located_pose"] = poseToJson(first.located_pose);
    j["grasp"] = {{"index", first.grasp}, {"theta", first.grasp_theta}};
    j["regrasps"] = first.regrasps;
  }
  j["task_steps"] = steps;
  if (plan.sensed) j["sensed"] = sensedJson(*plan.sensed);
  Json ops = Json::array();
  for (const PlanOp& op : plan.ops) ops.push_back(opJson(op, canonical));
  j["steps"] = ops;
  j["metrics"] = {{"duration_s", plan.metrics.duration_s},
                  {"joint_travel", plan.metrics.joint_travel},
                  {"min_clearance", plan.metrics.min_clearance}};
  if (with_timings) {
    Json timing = Json::object();
    for (const auto& [stage, ms] : plan.timing_ms) timing[stage] = ms;
    j["timing_ms"] = timing;
  }
  return j;
}

}  // namespace

const char* toString(PlanOp::Kind kind) { return kKindNames[static_cast<int>(kind)]; }

StageStatus Plan::outcome() const {
  if (status == Status::Ok) return StageStatus::Ok;
  if (failed_stage == "cancelled") return StageStatus::Cancelled;
  if (failed_stage == "timeout") return StageStatus::Timeout;
  return StageStatus::NoSolution;
}

const char* toString(Plan::Status status) { return status == Plan::Status::Ok ? "ok" : "failed"; }

std::string planToJson(const Plan& plan) { return planJson(plan, true).dump(2) + "\n"; }

Plan parsePlan(const std::string& json_text, const std::string& path) {
  const Json doc = parseJsonStrict(json_text, path);
  const JsonCursor c(doc, path);
  c.expectKeys({"format", "status", "scene", "task", "scene_fingerprint", "task_fingerprint",
                "seed", "failure", "final_pose", "located_pose", "grasp", "regrasps", "task_steps",
                "sensed", "steps", "metrics", "timing_ms"});
  const JsonCursor format = c.require("format");
  if (format.string() != kFormat) format.fail(std::string("expected \"") + kFormat + "\"");
  Plan plan;
  plan.source = path;
  const JsonCursor status = c.require("status");
  if (status.string() == "ok") {
    plan.status = Plan::Status::Ok;
  } else if (status.string() == "failed") {
    plan.status = Plan::Status::Failed;
  } else {
    status.fail("expected \"ok\" or \"failed\"");
  }
  plan.scene = c.require("scene").string();
  plan.task = c.require("task").string();
  plan.scene_fingerprint = c.require("scene_fingerprint").string();
  if (auto t = c.optional("task_fingerprint")) plan.task_fingerprint = t->string();
  const JsonCursor seed = c.require("seed");
  if (seed.number() < 0 || seed.number() != std::floor(seed.number()))
    seed.fail("must be a whole number >= 0");
  plan.seed = static_cast<uint64_t>(seed.number());
  if (auto f = c.optional("failure")) {
    f->expectKeys({"stage", "reason", "rejected"});
    plan.failed_stage = f->require("stage").string();
    plan.failure_reason = f->require("reason").string();
    for (const JsonCursor& r : f->require("rejected").elements()) {
      r.expectKeys({"stage", "candidate", "reason"});
      plan.rejected.push_back({r.require("stage").string(), r.require("candidate").string(),
                               r.require("reason").string()});
    }
  }
  for (const JsonCursor& s : c.require("task_steps").elements()) {
    s.expectKeys({"index", "part", "on", "final_pose", "located_pose", "located_score",
                  "located_alternatives", "located_note", "grasp", "regrasps", "cost", "sensed"});
    PlannedStep step;
    step.index = s.require("index").integer();
    step.part = s.require("part").nonEmptyString();
    step.on = s.require("on").nonEmptyString();
    step.final_pose = s.require("final_pose").pose();
    step.located_pose = s.require("located_pose").pose();
    step.located_score = s.require("located_score").number();
    if (const auto n = s.optional("located_alternatives")) {
      step.located_alternatives = n->integer();
      if (step.located_alternatives < 0) n->fail("must be >= 0");
    }
    if (const auto note = s.optional("located_note")) step.located_note = note->string();
    const JsonCursor g = s.require("grasp");
    g.expectKeys({"index", "theta"});
    step.grasp = g.require("index").integer();
    step.grasp_theta = g.require("theta").number();
    step.regrasps = s.require("regrasps").integer();
    const JsonCursor cost = s.require("cost");
    cost.expectKeys({"duration_s", "min_clearance"});
    step.cost_duration = cost.require("duration_s").number();
    step.cost_clearance = cost.require("min_clearance").number();
    if (const auto sensed = s.optional("sensed")) step.sensed = parseSensed(*sensed);
    plan.task_steps.push_back(step);
  }
  if (const auto sensed = c.optional("sensed")) plan.sensed = parseSensed(*sensed);
  for (const JsonCursor& op : c.require("steps").elements()) plan.ops.push_back(parseOp(op));
  const JsonCursor m = c.require("metrics");
  m.expectKeys({"duration_s", "joint_travel", "min_clearance"});
  plan.metrics.duration_s = m.require("duration_s").nonNegative();
  plan.metrics.joint_travel = m.require("joint_travel").nonNegative();
  plan.metrics.min_clearance = m.require("min_clearance").number();
  if (auto t = c.optional("timing_ms")) {
    for (const auto& [stage, ms] : t->members()) plan.timing_ms.emplace_back(stage, ms.number());
  }
  if (plan.status == Plan::Status::Ok && plan.ops.empty()) {
    c.require("steps").fail("an ok plan has no operations");
  }
  return plan;
}

Plan loadPlan(const std::string& path) { return parsePlan(readFile(path, kMaxJsonBytes), path); }

void savePlan(const Plan& plan, const std::string& path) {
  writeFileAtomically(path, planToJson(plan));
}

// Numbers to 1e-9: a pose read back from its roll-pitch-yaw angles differs from the one
// written in the last bits, and must still be the same plan.
void roundNumbers(Json& j) {
  if (j.is_number_float()) {
    const double v = j.get<double>();
    char text[32];
    const double rounded = std::round(v * 1e9) / 1e9;
    std::snprintf(text, sizeof text, "%.9f", rounded == 0.0 ? 0.0 : rounded);
    j = std::string(text);
  } else if (j.is_structured()) {
    for (Json& child : j) roundNumbers(child);
  }
}

std::string planDigest(const Plan& plan) {
  Json j = planJson(plan, false);
  roundNumbers(j);
  Digest d;
  d.add(j.dump());
  return d.hex();
}

std::string taskFingerprint(const Task& task) {
  Digest d;
  d.add(std::string("handey-task-content/1"));
  d.add(taskToJson(task));
  return d.hex();
}

std::string sceneFingerprint(const Scene& scene) {
  Digest d;
  d.add(std::string("handey-scene-state/2"));
  d.add(scene.robot.urdf_resolved);
  addFilesToDigest(d, scene);
  d.add(scene.robot.base_pose);
  d.add(scene.robot.tool_link);
  addToDigest(d, scene.gripper);
  for (const Body& b : scene.bodies()) addToDigest(d, b);
  for (double q : scene.state.q) d.add(q);
  d.add(scene.state.gripper_opening);
  d.add(scene.state.known ? 1 : 0);
  d.add(scene.held() ? *scene.held() : std::string());
  if (scene.held()) d.add(scene.heldInTool());
  d.add(scene.v_area.min);
  d.add(scene.v_area.max);
  d.add(scene.regrasp_area.min);
  d.add(scene.regrasp_area.max);
  return d.hex();
}

}  // namespace handey
