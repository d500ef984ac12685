#include "ui/controllers/relation_controller.hpp"

#include <QFileInfo>
#include <cmath>
#include <exception>
#include <iomanip>
#include <sstream>
#include <utility>

#include "core/common/error.hpp"
#include "core/task/solve_step.hpp"

namespace handey {
namespace {

QString qs(const std::string& text) { return QString::fromStdString(text); }

std::string vectorText(const Eigen::Vector3d& v) {
  std::ostringstream ss;
  ss << std::fixed << std::setprecision(3) << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  std::string text = ss.str();
  // "-0.000" reads as a sign error to an operator.
  for (std::size_t at = text.find("-0.000"); at != std::string::npos; at = text.find("-0.000")) {
    const char next = at + 6 < text.size() ? text[at + 6] : ')';
    if (next >= '0' && next <= '9') break;
    text.erase(at, 1);
  }
  return text;
}

QString relationList(const std::vector<int>& indices) {
  QStringList items;
  for (int i : indices) items << QString::number(i + 1);
  if (items.size() == 1) return "relation " + items.front();
  const QString last = items.takeLast();
  return "relations " + items.join(", ") + " and " + last;
}

StepSolution fromReport(const SolveReport& report, const std::string& part_a) {
  StepSolution s;
  s.report = report;
  s.a_world = report.pose_world;
  s.a_rel = report.pose_rel;
  s.free_dof = report.free_dof;
  s.conflicts = report.conflicts;
  for (const FreeDof& dof : report.free_dof) {
    s.free_dof_text << qs(
        (dof.kind == FreeDof::Kind::Translation ? "translation along " : "rotation about ") +
        vectorText(dof.axis));
  }
  const QString a = qs(part_a);
  switch (report.status) {
    case SolveReport::Status::Ok:
      s.status = StepSolution::Status::Ok;
      s.summary = QString("%1 is fully placed").arg(a);
      break;
    case SolveReport::Status::Underconstrained:
      s.status = StepSolution::Status::Underconstrained;
      s.summary = QString("%1 keeps %2 degree(s) of freedom: %3 (in the frame of B)")
                      .arg(a)
                      .arg(report.free_dof.size())
                      .arg(s.free_dof_text.join(", "));
      break;
    case SolveReport::Status::Inconsistent:
      s.status = StepSolution::Status::Inconsistent;
      s.reason = qs(report.conflict_reason);
      s.summary =
          QString("%1 cannot hold together: %2").arg(relationList(report.conflicts), s.reason);
      break;
  }
  return s;
}

}  // namespace

const char* toString(StepSolution::Status status) {
  switch (status) {
    case StepSolution::Status::None:
      return "none";
    case StepSolution::Status::Ok:
      return "ok";
    case StepSolution::Status::Underconstrained:
      return "underconstrained";
    case StepSolution::Status::Inconsistent:
      return "inconsistent";
    case StepSolution::Status::Error:
      return "error";
  }
  return "?";
}

RelationController::RelationController(QObject* parent) : QObject(parent) {
  qRegisterMetaType<handey::StepSolution>("handey::StepSolution");
}

RelationController::~RelationController() = default;

// --- state ---

const TaskStep* RelationController::stepOrNull() const {
  if (step_ < 0 || step_ >= static_cast<int>(task_.steps.size())) return nullptr;
  return &task_.steps[step_];
}

QString RelationController::partA() const {
  const TaskStep* s = stepOrNull();
  return s ? qs(s->place) : QString();
}

QString RelationController::partB() const {
  const TaskStep* s = stepOrNull();
  return s ? qs(s->on) : QString();
}

const std::vector<Relation>& RelationController::relations() const {
  static const std::vector<Relation> kNone;
  const TaskStep* s = stepOrNull();
  return s ? s->relations : kNone;
}

QString RelationController::describe(int index) const {
  const TaskStep* s = stepOrNull();
  if (!s || index < 0 || index >= static_cast<int>(s->relations.size())) return {};
  const auto resolved = [&](const std::vector<int>& faces) {
    return index < static_cast<int>(faces.size()) ? faces[index] : -1;
  };
  return qs(handey::describe(s->relations[index], s->place, s->on,
                             resolved(solution_.report.face_a), resolved(solution_.report.face_b)));
}

QStringList RelationController::descriptions() const {
  QStringList list;
  for (int i = 0; i < relationCount(); ++i) list << describe(i);
  return list;
}

QString RelationController::undoText() const { return undo_.empty() ? "" : qs(undo_.back().label); }

QString RelationController::redoText() const { return redo_.empty() ? "" : qs(redo_.back().label); }

int RelationController::faceCount(const std::string& body) const {
  if (!scene_) return -1;
  const Body* b = scene_->findBody(body);
  if (!b || !b->geometry) return -1;
  return static_cast<int>(b->geometry->faces().size());
}

QString RelationController::checkFaces(int face_a, int face_b) const {
  if (!scene_) return "no scene is loaded";
  const TaskStep* s = stepOrNull();
  if (!s || s->place.empty() || s->on.empty()) return "choose the parts A and B first";
  const auto check = [&](const std::string& body, int face) -> QString {
    const int count = faceCount(body);
    if (count < 0) return QString("'%1' is not a body of the scene").arg(qs(body));
    if (face < 0 || face >= count) {
      return QString("%1 has no face %2 (it has faces 0 to %3)")
          .arg(qs(body))
          .arg(face)
          .arg(count - 1);
    }
    return {};
  };
  QString why = check(s->place, face_a);
  if (why.isEmpty()) why = check(s->on, face_b);
  return why;
}

void RelationController::reject(const QString& message) { emit errorOccurred(message); }

// --- changes ---

void RelationController::commit(Task task, const std::string& label) {
  undo_.push_back({task_, step_, label});
  redo_.clear();
  task_ = std::move(task);
  modified_ = true;
  dropInvalidPicks();
  emit relationsChanged();
  emit historyChanged();
  emit statusChanged(qs("Relations: " + label));
  solve();
}

void RelationController::restore(const Snapshot& snapshot) {
  task_ = snapshot.task;
  step_ = snapshot.step;
  modified_ = true;
  dropInvalidPicks();
  emit relationsChanged();
  emit historyChanged();
  solve();
}

bool RelationController::undo() {
  if (undo_.empty()) {
    reject("Nothing to undo");
    return false;
  }
  Snapshot previous = std::move(undo_.back());
  undo_.pop_back();
  redo_.push_back({task_, step_, previous.label});
  emit statusChanged(qs("Undo " + previous.label));
  restore(previous);
  return true;
}

bool RelationController::redo() {
  if (redo_.empty()) {
    reject("Nothing to redo");
    return false;
  }
  Snapshot next = std::move(redo_.back());
  redo_.pop_back();
  undo_.push_back({task_, step_, next.label});
  emit statusChanged(qs("Redo " + next.label));
  restore(next);
  return true;
}

void RelationController::dropInvalidPicks() {
  const TaskStep* s = stepOrNull();
  const bool had = picked_a_ || picked_b_;
  const auto valid = [&](const std::optional<int>& pick, const std::string& body) {
    return pick && s && *pick >= 0 && *pick < faceCount(body);
  };
  if (picked_a_ && !valid(picked_a_, s ? s->place : "")) picked_a_.reset();
  if (picked_b_ && !valid(picked_b_, s ? s->on : "")) picked_b_.reset();
  if (had && !picked_a_ && !picked_b_) emit pickChanged();
}

void RelationController::setScene(const Scene& scene) {
  scene_ = scene;
  dropInvalidPicks();
  solve();
}

bool RelationController::setParts(const QString& part_a, const QString& part_b) {
  if (!scene_) {
    reject("Cannot choose the parts: no scene is loaded");
    return false;
  }
  const std::string a = part_a.toStdString();
  const std::string b = part_b.toStdString();
  const Body* body_a = scene_->findBody(a);
  const Body* body_b = scene_->findBody(b);
  if (!body_a) {
    reject(QString("Cannot place '%1': it is not a body of the scene").arg(part_a));
    return false;
  }
  if (body_a->role != BodyRole::Part) {
    reject(QString("Cannot place '%1': it is %2, only parts can be placed")
               .arg(part_a, toString(body_a->role)));
    return false;
  }
  if (!body_b) {
    reject(QString("Cannot place %1 on '%2': it is not a body of the scene").arg(part_a, part_b));
    return false;
  }
  if (body_b->role == BodyRole::Clutter) {
    reject(QString("Cannot place %1 on '%2': it is clutter, unknown to the planner")
               .arg(part_a, part_b));
    return false;
  }
  if (a == b) {
    reject(QString("Cannot place '%1' on itself").arg(part_a));
    return false;
  }
  const TaskStep* s = stepOrNull();
  if (s && s->place == a && s->on == b) return true;
  if (s) {
    const int faces_a = static_cast<int>(body_a->geometry->faces().size());
    const int faces_b = static_cast<int>(body_b->geometry->faces().size());
    for (std::size_t i = 0; i < s->relations.size(); ++i) {
      const Relation& r = s->relations[i];
      const bool bad_a = r.a.face && *r.a.face >= faces_a;
      const bool bad_b = r.b.face && *r.b.face >= faces_b;
      if (bad_a || bad_b) {
        reject(QString("Cannot place %1 on %2: relation %3 (%4) names a face %5 does not have")
                   .arg(part_a, part_b)
                   .arg(i + 1)
                   .arg(describe(static_cast<int>(i)))
                   .arg(bad_a ? part_a : part_b));
        return false;
      }
    }
  }
  Task next = task_;
  if (next.steps.empty()) next.steps.emplace_back();
  next.steps[step_].place = a;
  next.steps[step_].on = b;
  picked_a_.reset();
  picked_b_.reset();
  emit pickChanged();
  commit(std::move(next), "place " + a + " on " + b);
  return true;
}

bool RelationController::setCurrentStep(int index) {
  if (index < 0 || index >= stepCount()) {
    reject(QString("The task has no step %1 (it has %2)").arg(index + 1).arg(stepCount()));
    return false;
  }
  if (index == step_) return true;
  step_ = index;
  picked_a_.reset();
  picked_b_.reset();
  emit pickChanged();
  emit relationsChanged();
  solve();
  return true;
}

bool RelationController::setPickedFace(const QString& part, int face) {
  if (!scene_) {
    reject("Cannot pick a face: no scene is loaded");
    return false;
  }
  const TaskStep* s = stepOrNull();
  if (!s || s->place.empty() || s->on.empty()) {
    reject("Cannot pick a face: choose the parts A and B first");
    return false;
  }
  const std::string name = part.toStdString();
  if (name != s->place && name != s->on) {
    reject(QString("Cannot pick a face of '%1': this step places %2 on %3")
               .arg(part, qs(s->place), qs(s->on)));
    return false;
  }
  const int count = faceCount(name);
  if (face < 0 || face >= count) {
    reject(QString("Cannot pick face %1 of %2: it has faces 0 to %3")
               .arg(face)
               .arg(part)
               .arg(count - 1));
    return false;
  }
  (name == s->place ? picked_a_ : picked_b_) = face;
  emit pickChanged();
  emit statusChanged(QString("Picked face %1 of %2").arg(face).arg(part));
  return true;
}

void RelationController::clearPicks() {
  if (!picked_a_ && !picked_b_) return;
  picked_a_.reset();
  picked_b_.reset();
  emit pickChanged();
}

bool RelationController::addRelation(RelationType type, Sense sense, double offset) {
  if (!picked_a_ || !picked_b_) {
    const TaskStep* s = stepOrNull();
    const QString a = s && !s->place.empty() ? qs(s->place) : QString("A");
    const QString b = s && !s->on.empty() ? qs(s->on) : QString("B");
    reject(QString("Cannot add a relation: pick a face of %1 and a face of %2 first (%3)")
               .arg(a, b,
                    !picked_a_ && !picked_b_ ? QString("none picked")
                    : picked_a_              ? "no face of " + b + " picked"
                                             : "no face of " + a + " picked"));
    return false;
  }
  const int face_a = *picked_a_;
  const int face_b = *picked_b_;
  if (!addRelationFaces(type, face_a, face_b, sense, offset)) return false;
  clearPicks();
  return true;
}

bool RelationController::addRelationFaces(RelationType type, int face_a, int face_b, Sense sense,
                                          double offset) {
  if (const QString why = checkFaces(face_a, face_b); !why.isEmpty()) {
    reject("Cannot add the relation: " + why);
    return false;
  }
  if (!std::isfinite(offset)) {
    reject("Cannot add the relation: the offset is not a finite number");
    return false;
  }
  Relation r;
  r.type = type;
  r.a.face = face_a;
  r.b.face = face_b;
  r.sense = type == RelationType::Parallel ? sense : Sense::Either;
  r.offset = type == RelationType::Parallel ? 0.0 : offset;
  Task next = task_;
  next.steps[step_].relations.push_back(r);
  commit(std::move(next),
         "add relation " + handey::describe(r, task_.steps[step_].place, task_.steps[step_].on));
  return true;
}

bool RelationController::editRelation(int index, RelationType type, Sense sense, int face_a,
                                      int face_b, double offset) {
  if (index < 0 || index >= relationCount()) {
    reject(QString("Cannot edit relation %1: there are %2").arg(index + 1).arg(relationCount()));
    return false;
  }
  if (const QString why = checkFaces(face_a, face_b); !why.isEmpty()) {
    reject(QString("Cannot edit relation %1: %2").arg(index + 1).arg(why));
    return false;
  }
  if (!std::isfinite(offset)) {
    reject(QString("Cannot edit relation %1: the offset is not a finite number").arg(index + 1));
    return false;
  }
  Task next = task_;
  Relation& r = next.steps[step_].relations[index];
  const Relation before = r;
  r.type = type;
  r.a = Feature{};
  r.a.face = face_a;
  r.b = Feature{};
  r.b.face = face_b;
  r.sense = type == RelationType::Parallel ? sense : Sense::Either;
  r.offset = type == RelationType::Parallel ? 0.0 : offset;
  const bool same = before.type == r.type && before.a.face == r.a.face &&
                    before.b.face == r.b.face && before.sense == r.sense &&
                    before.offset == r.offset;
  if (same) return true;
  const TaskStep& s = next.steps[step_];
  commit(std::move(next), "edit relation " + std::to_string(index + 1) + " to " +
                              handey::describe(r, s.place, s.on));
  return true;
}

namespace {
// The face of a feature as the solver resolved it (a point feature has no index of its own).
int faceOf(const Feature& f, const std::vector<int>& resolved, int index) {
  if (f.face) return *f.face;
  return index < static_cast<int>(resolved.size()) ? resolved[index] : -1;
}
}  // namespace

bool RelationController::setRelationType(int index, RelationType type) {
  if (index < 0 || index >= relationCount()) {
    reject(QString("Cannot edit relation %1: there are %2").arg(index + 1).arg(relationCount()));
    return false;
  }
  const Relation& r = relations()[index];
  const Sense sense =
      type == RelationType::Parallel && r.type != RelationType::Parallel ? Sense::Either : r.sense;
  return editRelation(index, type, sense, faceOf(r.a, solution_.report.face_a, index),
                      faceOf(r.b, solution_.report.face_b, index), r.offset);
}

bool RelationController::setRelationSense(int index, Sense sense) {
  if (index < 0 || index >= relationCount()) {
    reject(QString("Cannot edit relation %1: there are %2").arg(index + 1).arg(relationCount()));
    return false;
  }
  const Relation& r = relations()[index];
  if (r.type != RelationType::Parallel) {
    reject(QString("Cannot set the sense of relation %1: only parallel relations have one")
               .arg(index + 1));
    return false;
  }
  return editRelation(index, r.type, sense, faceOf(r.a, solution_.report.face_a, index),
                      faceOf(r.b, solution_.report.face_b, index), r.offset);
}

bool RelationController::setRelationFaces(int index, int face_a, int face_b) {
  if (index < 0 || index >= relationCount()) {
    reject(QString("Cannot edit relation %1: there are %2").arg(index + 1).arg(relationCount()));
    return false;
  }
  const Relation& r = relations()[index];
  return editRelation(index, r.type, r.sense, face_a, face_b, r.offset);
}

bool RelationController::setRelationOffset(int index, double offset) {
  if (index < 0 || index >= relationCount()) {
    reject(QString("Cannot edit relation %1: there are %2").arg(index + 1).arg(relationCount()));
    return false;
  }
  const Relation& r = relations()[index];
  if (r.type == RelationType::Parallel) {
    reject(QString("Cannot set the offset of relation %1: parallel relations have none")
               .arg(index + 1));
    return false;
  }
  return editRelation(index, r.type, r.sense, faceOf(r.a, solution_.report.face_a, index),
                      faceOf(r.b, solution_.report.face_b, index), offset);
}

bool RelationController::removeRelation(int index) {
  if (index < 0 || index >= relationCount()) {
    reject(QString("Cannot delete relation %1: there are %2").arg(index + 1).arg(relationCount()));
    return false;
  }
  const std::string text = describe(index).toStdString();
  Task next = task_;
  auto& list = next.steps[step_].relations;
  list.erase(list.begin() + index);
  commit(std::move(next), "delete relation " + text);
  return true;
}

// --- solving ---

void RelationController::solve() {
  const TaskStep* s = stepOrNull();
  StepSolution result;
  if (!scene_ || !s || s->place.empty() || s->on.empty() || s->relations.empty()) {
    result.summary = !scene_                                   ? "No scene"
                     : !s || s->place.empty() || s->on.empty() ? "Choose the parts A and B"
                                                               : "No relations yet";
  } else {
    try {
      result = fromReport(solveStep(*scene_, task_, step_), s->place);
    } catch (const std::exception& e) {
      result.status = StepSolution::Status::Error;
      result.reason = qs(e.what());
      result.summary = "Cannot solve the relations: " + result.reason;
    }
  }
  solution_ = std::move(result);
  if (solution_.status == StepSolution::Status::Error) emit errorOccurred(solution_.summary);
  emit solved(solution_);
}

// --- files ---

bool RelationController::loadTask(const QString& path) {
  const std::string file = QFileInfo(path).absoluteFilePath().toStdString();
  Task loaded;
  try {
    loaded = handey::loadTask(file);
    if (scene_) {
      // Every step must make sense in this workcell: parts that exist, faces they have.
      for (std::size_t k = 0; k < loaded.steps.size(); ++k) {
        const TaskStep& s = loaded.steps[k];
        const std::string field = "steps[" + std::to_string(k) + "]";
        const Body* a = scene_->findBody(s.place);
        const Body* b = scene_->findBody(s.on);
        if (!a || a->role != BodyRole::Part) {
          throw InputError(file, field + ".place",
                           "'" + s.place + "' is not a part of the scene " + scene_->source);
        }
        if (!b || b->role == BodyRole::Clutter) {
          throw InputError(file, field + ".on",
                           "'" + s.on + "' is not a modelled body of the scene " + scene_->source);
        }
        for (std::size_t i = 0; i < s.relations.size(); ++i) {
          const std::string rf = field + ".relations[" + std::to_string(i) + "]";
          resolveFeature(*a->geometry, s.relations[i].a, file, rf + ".a");
          resolveFeature(*b->geometry, s.relations[i].b, file, rf + ".b");
        }
      }
    }
  } catch (const std::exception& e) {
    const QString what = qs(e.what());
    // InputError's message already starts with the file; other errors get it here.
    reject(what.contains(QFileInfo(path).fileName())
               ? "Cannot load task: " + what
               : QString("Cannot load task %1: %2").arg(path, what));
    return false;
  }
  task_ = std::move(loaded);
  step_ = 0;
  undo_.clear();
  redo_.clear();
  picked_a_.reset();
  picked_b_.reset();
  task_path_ = qs(file);
  modified_ = false;
  emit pickChanged();
  emit historyChanged();
  emit relationsChanged();
  emit taskLoaded(task_path_);
  emit statusChanged(
      QString("Loaded task %1: %2 step(s)").arg(QFileInfo(path).fileName()).arg(stepCount()));
  solve();
  return true;
}

bool RelationController::saveTask(const QString& path) {
  const std::string file = QFileInfo(path).absoluteFilePath().toStdString();
  if (task_.steps.empty()) {
    reject(QString("Cannot save task %1: it has no step").arg(path));
    return false;
  }
  for (std::size_t k = 0; k < task_.steps.size(); ++k) {
    const TaskStep& s = task_.steps[k];
    if (s.place.empty() || s.on.empty() || s.relations.empty()) {
      reject(QString("Cannot save task %1: step %2 needs %3")
                 .arg(path)
                 .arg(k + 1)
                 .arg(s.place.empty() || s.on.empty() ? "the parts A and B"
                                                      : "at least one relation"));
      return false;
    }
  }
  try {
    Task out = task_;
    out.source = file;
    handey::saveTask(out, file);
  } catch (const std::exception& e) {
    reject(QString("Cannot save task %1: %2").arg(path, qs(e.what())));
    return false;
  }
  task_.source = file;
  task_path_ = qs(file);
  modified_ = false;
  emit taskSaved(task_path_);
  emit statusChanged(QString("Saved task %1").arg(QFileInfo(path).fileName()));
  return true;
}

}  // namespace handey
