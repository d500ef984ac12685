#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/common/json_internal.hpp"
#include "core/task/task.hpp"

namespace handey {
namespace {

constexpr const char* kTaskFormat = "handey-task/1";

Feature readFeature(const JsonCursor& c) {
  Feature f;
  if (!c.json().is_object())
    c.fail("a feature is {\"face\": N} or {\"point\": [x,y,z], \"normal\": [x,y,z]}");
  for (const char* planar_only : {"edge", "vertex", "axis", "cylinder", "sphere"}) {
    if (c.has(planar_only)) {
      c.fail(std::string("'") + planar_only +
             "' is not a planar feature: relations take planar faces, given as "
             "{\"face\": N} or {\"point\": [x,y,z], \"normal\": [x,y,z]}");
    }
  }
  c.expectKeys({"face", "point", "normal"});
  if (c.has("face")) {
    if (c.has("point") || c.has("normal"))
      c.fail("give either \"face\" or \"point\" and \"normal\", not both");
    const int index = c.require("face").integer();
    if (index < 0) c.require("face").fail("a face index is 0 or more");
    f.face = index;
    return f;
  }
  if (!c.has("point") || !c.has("normal")) {
    c.fail("a feature needs \"face\", or both \"point\" and \"normal\"");
  }
  f.point = c.require("point").vec3();
  f.normal = c.require("normal").vec3();
  if (f.normal.norm() < 1e-12) c.require("normal").fail("the normal must not be zero");
  return f;
}

Relation readRelation(const JsonCursor& c, const std::string& file) {
  c.expectKeys({"type", "a", "b", "offset", "sense"});
  Relation r;
  r.origin = file;
  const JsonCursor type = c.require("type");
  const auto parsed = relationTypeFromString(type.string());
  if (!parsed)
    type.fail("unknown relation type '" + type.string() + "' (against, coplanar, parallel)");
  r.type = *parsed;
  r.a = readFeature(c.require("a"));
  r.b = readFeature(c.require("b"));
  if (auto offset = c.optional("offset")) {
    if (r.type == RelationType::Parallel)
      offset->fail("'offset' applies to against and coplanar only");
    r.offset = offset->number();
  }
  if (auto sense = c.optional("sense")) {
    if (r.type != RelationType::Parallel) sense->fail("'sense' applies to parallel only");
    const auto s = senseFromString(sense->string());
    if (!s) sense->fail("unknown sense '" + sense->string() + "' (same, opposite, either)");
    r.sense = *s;
  }
  return r;
}

Json featureJson(const Feature& f) {
  if (f.face) return Json{{"face", *f.face}};
  return Json{{"point", toJson(Eigen::VectorXd(f.point))},
              {"normal", toJson(Eigen::VectorXd(f.normal))}};
}

}  // namespace

Task parseTask(const std::string& json_text, const std::string& path) {
  const Json doc = parseJsonStrict(json_text, path);
  const JsonCursor root(doc, path);
  root.expectKeys({"format", "name", "steps"});
  const JsonCursor format = root.require("format");
  if (format.string() != kTaskFormat) {
    format.fail("unsupported format '" + format.string() + "' (expected " + kTaskFormat + ")");
  }
  Task task;
  task.source = path;
  if (auto name = root.optional("name")) task.name = name->string();
  const JsonCursor steps = root.require("steps");
  if (steps.size() == 0) steps.fail("a task needs at least one step");
  if (steps.size() > kMaxTaskSteps) {
    steps.fail("has " + std::to_string(steps.size()) + " steps, more than the limit of " +
               std::to_string(kMaxTaskSteps));
  }
  for (const JsonCursor& s : steps.elements()) {
    s.expectKeys({"place", "on", "relations", "reference"});
    TaskStep step;
    step.place = s.require("place").nonEmptyString();
    step.on = s.require("on").nonEmptyString();
    if (step.place == step.on) {
      s.require("on").fail("a relation between a part and itself: '" + step.place +
                           "' cannot be placed on itself");
    }
    const JsonCursor relations = s.require("relations");
    if (relations.size() == 0) relations.fail("a step needs at least one relation");
    if (relations.size() > kMaxStepRelations) {
      relations.fail("has " + std::to_string(relations.size()) +
                     " relations, more than the limit of " + std::to_string(kMaxStepRelations));
    }
    for (const JsonCursor& r : relations.elements()) {
      Relation relation = readRelation(r, path);
      relation.origin = path + ": " + r.field();
      step.relations.push_back(std::move(relation));
    }
    if (auto reference = s.optional("reference")) step.reference = reference->pose();
    task.steps.push_back(std::move(step));
  }
  return task;
}

Task loadTask(const std::string& path) { return parseTask(readFile(path, kMaxJsonBytes), path); }

std::string taskToJson(const Task& task) {
  Json steps = Json::array();
  for (const TaskStep& step : task.steps) {
    Json relations = Json::array();
    for (const Relation& r : step.relations) {
      Json j = {{"type", toString(r.type)}, {"a", featureJson(r.a)}, {"b", featureJson(r.b)}};
      if (r.type != RelationType::Parallel && r.offset != 0.0) j["offset"] = r.offset;
      if (r.type == RelationType::Parallel) j["sense"] = toString(r.sense);
      relations.push_back(std::move(j));
    }
    Json s = {{"place", step.place}, {"on", step.on}, {"relations", std::move(relations)}};
    if (step.reference) s["reference"] = poseToJson(*step.reference);
    steps.push_back(std::move(s));
  }
  Json doc = {{"format", kTaskFormat}};
  if (!task.name.empty()) doc["name"] = task.name;
  doc["steps"] = std::move(steps);
  return formatJson(doc);
}

void saveTask(const Task& task, const std::string& path) {
  writeFileAtomically(path, taskToJson(task));
}

}  // namespace handey
