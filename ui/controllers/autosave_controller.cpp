#include "ui/controllers/autosave_controller.hpp"

#include <signal.h>
#include <unistd.h>

#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QJsonDocument>
#include <QJsonObject>
#include <QJsonValue>
#include <QSet>
#include <QStandardPaths>
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <exception>
#include <fstream>
#include <sstream>
#include <string>

#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/task/plan.hpp"
#include "core/task/task.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

constexpr const char* kFormat = "handey-recovery/1";
constexpr const char* kRecoverySuffix = ".recovery.json";
// A recovery file is small (a task and a few paths); anything larger is not one.
constexpr std::size_t kMaxRecoveryBytes = std::size_t{64} << 20;

QString qs(const std::string& text) { return QString::fromStdString(text); }

// The kernel's identity of this boot: a recovery file from an earlier boot belongs to a
// session that cannot be running, whatever process has its pid now.
QString bootId() {
  static const QString id = [] {
    std::ifstream in("/proc/sys/kernel/random/boot_id");
    std::string line;
    std::getline(in, line);
    return qs(line).trimmed();
  }();
  return id;
}

// When the process started (clock ticks after boot, /proc/PID/stat field 22), 0 when unknown:
// with the boot id it tells a crashed session from a new process that reused its pid.
qint64 processStartTicks(qint64 pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(in, line)) return 0;
  // The command name (field 2) is in parentheses and may hold spaces: count after the last ')'.
  const std::size_t close = line.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream fields(line.substr(close + 1));
  std::string field;
  for (int i = 3; i <= 22 && (fields >> field); ++i) {
    if (i == 22) {
      try {
        return std::stoll(field);
      } catch (const std::exception&) {
        return 0;
      }
    }
  }
  return 0;
}

bool processExists(qint64 pid) {
  if (pid <= 0) return false;  // 0 and negative ids name process groups, never a session
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH;
}

bool sessionRunning(qint64 pid, const QString& boot_id, qint64 start_ticks) {
  if (!boot_id.isEmpty() && boot_id != bootId()) return false;
  if (!processExists(pid)) return false;
  if (start_ticks != 0) {
    const qint64 now = processStartTicks(pid);
    if (now != 0 && now != start_ticks) return false;
  }
  return true;
}

// "session-123.recovery.json" -> 123; -1 for any other name.
qint64 pidFromName(const QString& name) {
  if (!name.startsWith("session-") || !name.endsWith(kRecoverySuffix)) return -1;
  const QString digits =
      name.mid(8, name.size() - 8 - static_cast<int>(std::strlen(kRecoverySuffix)));
  bool ok = false;
  const qint64 pid = digits.toLongLong(&ok);
  return ok && pid > 0 ? pid : -1;
}

// Reads the recovery file's fields with errors that name the file and the field.
class Fields {
 public:
  Fields(const QJsonObject& object, std::string file) : o_(object), file_(std::move(file)) {}

  [[noreturn]] void fail(const QString& field, const std::string& message) const {
    throw InputError(file_, field.toStdString(), message);
  }
  void expectKeys(const QSet<QString>& allowed) const {
    for (auto it = o_.begin(); it != o_.end(); ++it) {
      if (!allowed.contains(it.key())) fail(it.key(), "unknown key");
    }
  }
  QJsonValue require(const QString& key) const {
    if (!o_.contains(key)) fail(key, "missing");
    return o_.value(key);
  }
  QString string(const QString& key, bool allow_empty = true) const {
    const QJsonValue v = require(key);
    if (!v.isString()) fail(key, "must be a string");
    if (!allow_empty && v.toString().isEmpty()) fail(key, "must not be empty");
    return v.toString();
  }
  qint64 integer(const QString& key, qint64 min) const {
    const QJsonValue v = require(key);
    const double d = v.toDouble(-1.0);
    if (!v.isDouble() || d != static_cast<double>(static_cast<qint64>(d)) || d < min)
      fail(key, "must be an integer of at least " + std::to_string(min));
    return static_cast<qint64>(d);
  }
  bool boolean(const QString& key) const {
    const QJsonValue v = require(key);
    if (!v.isBool()) fail(key, "must be true or false");
    return v.toBool();
  }

 private:
  const QJsonObject& o_;
  std::string file_;
};

struct RecoveryFile {
  RecoveryInfo info;
  QString task_json;  ///< "" when the session had no complete task
  QString boot_id;
  qint64 start_ticks = 0;
};

QString describeSession(const RecoveryInfo& info) {
  QStringList parts;
  parts << QFileInfo(info.scene_path).fileName();
  if (info.step_count > 0 || !info.part_a.isEmpty()) {
    QString task = QString("%1 relation(s) placing %2 on %3")
                       .arg(info.relation_count)
                       .arg(info.part_a.isEmpty() ? "?" : info.part_a,
                            info.part_b.isEmpty() ? "?" : info.part_b);
    if (info.step_count > 1)
      task += QString(" (step %1 of %2)").arg(info.current_step + 1).arg(info.step_count);
    task += info.task_path.isEmpty() ? QString(", untitled task")
                                     : QString(", task %1%2")
                                           .arg(QFileInfo(info.task_path).fileName(),
                                                info.task_modified ? " with unsaved changes" : "");
    parts << task;
  }
  parts << QString("%1 mode").arg(modeLabel(info.mode).toLower());
  if (!info.plan_digest.isEmpty()) parts << "an approved plan";
  return parts.join(", ") +
         QString("; saved %1").arg(info.saved_at.toLocalTime().toString("yyyy-MM-dd hh:mm:ss"));
}

RecoveryFile readRecoveryFile(const QString& path) {
  const std::string file = path.toStdString();
  const std::string text = readFile(file, kMaxRecoveryBytes);
  QJsonParseError error{};
  const QJsonDocument doc = QJsonDocument::fromJson(QByteArray::fromStdString(text), &error);
  if (error.error != QJsonParseError::NoError) {
    throw InputError(file, "",
                     "not valid JSON at byte " + std::to_string(error.offset) + ": " +
                         error.errorString().toStdString());
  }
  if (!doc.isObject()) throw InputError(file, "", "must be a JSON object");
  const QJsonObject root = doc.object();
  const Fields f(root, file);
  f.expectKeys({"format", "pid", "boot_id", "process_start", "saved_at", "scene", "mode", "task",
                "task_path", "task_modified", "current_step", "part_a", "part_b", "plan"});
  if (f.string("format") != kFormat)
    f.fail("format", "unsupported format (expected " + std::string(kFormat) + ")");
  RecoveryFile out;
  RecoveryInfo& info = out.info;
  info.file = path;
  info.pid = f.integer("pid", 1);
  if (pidFromName(QFileInfo(path).fileName()) != info.pid)
    f.fail("pid", "does not match the file name");
  out.boot_id = f.string("boot_id");
  out.start_ticks = f.integer("process_start", 0);
  info.saved_at = QDateTime::fromString(f.string("saved_at"), Qt::ISODateWithMs);
  if (!info.saved_at.isValid()) f.fail("saved_at", "not an ISO 8601 date and time");
  info.scene_path = f.string("scene", false);
  const auto mode = operatingModeFromString(f.string("mode"));
  if (!mode) f.fail("mode", "unknown mode (autonomous, partially_automatic, monitoring)");
  info.mode = *mode;
  info.task_path = f.string("task_path");
  info.task_modified = f.boolean("task_modified");
  info.current_step = static_cast<int>(f.integer("current_step", 0));
  info.part_a = f.string("part_a");
  info.part_b = f.string("part_b");
  const QJsonValue task = f.require("task");
  if (task.isObject()) {
    out.task_json =
        QString::fromUtf8(QJsonDocument(task.toObject()).toJson(QJsonDocument::Compact));
    // The core's own reader checks the task, so a damaged one is caught here, not at restore.
    const Task parsed = parseTask(out.task_json.toStdString(), file + " (task)");
    info.step_count = static_cast<int>(parsed.steps.size());
    for (const TaskStep& s : parsed.steps)
      info.relation_count += static_cast<int>(s.relations.size());
    if (info.current_step >= info.step_count) f.fail("current_step", "beyond the task's steps");
  } else if (!task.isNull()) {
    f.fail("task", "must be a handey-task/1 object or null");
  }
  const QJsonValue plan = f.require("plan");
  if (plan.isObject()) {
    const QJsonObject p = plan.toObject();
    const Fields pf(p, file);
    pf.expectKeys({"digest", "scene_fingerprint", "file"});
    info.plan_digest = pf.string("digest", false);
    info.plan_scene_fingerprint = pf.string("scene_fingerprint");
    info.plan_file = pf.string("file", false);
    if (QFileInfo(info.plan_file).isRelative())
      info.plan_file = QFileInfo(path).absoluteDir().absoluteFilePath(info.plan_file);
  } else if (!plan.isNull()) {
    f.fail("plan", "must be {digest, scene_fingerprint, file} or null");
  }
  info.summary = describeSession(info);
  return out;
}

bool removeFile(const QString& path) { return !QFileInfo::exists(path) || QFile::remove(path); }

}  // namespace

AutosaveController::AutosaveController(WorkcellController& workcell, RelationController& relations,
                                       PlanController& plans, ModeController& modes, QString folder,
                                       QObject* parent)
    : QObject(parent),
      workcell_(workcell),
      relations_(relations),
      plans_(plans),
      modes_(modes),
      folder_(std::move(folder)),
      pid_(static_cast<qint64>(::getpid())) {
  if (folder_.isEmpty()) {
    folder_ = QDir(QStandardPaths::writableLocation(QStandardPaths::AppDataLocation))
                  .absoluteFilePath("recovery");
  }
  folder_ = QDir(folder_).absolutePath();
  timer_.setInterval(kDefaultIntervalMs);
  connect(&timer_, &QTimer::timeout, this, &AutosaveController::tick);
  // Any of these may change what a restore would bring back; tick() compares the state itself,
  // so a signal too many costs nothing but the comparison.
  connect(&workcell_, &WorkcellController::sceneLoaded, this, &AutosaveController::markDirty);
  connect(&workcell_, &WorkcellController::worldChanged, this, &AutosaveController::markDirty);
  connect(&relations_, &RelationController::relationsChanged, this, &AutosaveController::markDirty);
  connect(&relations_, &RelationController::historyChanged, this, &AutosaveController::markDirty);
  connect(&relations_, &RelationController::taskLoaded, this, &AutosaveController::markDirty);
  connect(&relations_, &RelationController::taskSaved, this, &AutosaveController::markDirty);
  connect(&modes_, &ModeController::modeChanged, this, &AutosaveController::markDirty);
  connect(&plans_, &PlanController::approvalChanged, this, &AutosaveController::markDirty);
  connect(&plans_, &PlanController::stateChanged, this, &AutosaveController::markDirty);
  connect(&plans_, &PlanController::worldChanged, this, &AutosaveController::markDirty);
}

AutosaveController::~AutosaveController() = default;

QString AutosaveController::recoveryFile() const {
  return QDir(folder_).absoluteFilePath(QString("session-%1%2").arg(pid_).arg(kRecoverySuffix));
}

QString AutosaveController::planCopyPath(const QString& digest) const {
  return QDir(folder_).absoluteFilePath(QString("session-%1-%2.plan.json").arg(pid_).arg(digest));
}

void AutosaveController::setInterval(int ms) { timer_.setInterval(std::max(ms, 1)); }

void AutosaveController::setProcessId(qint64 pid) {
  pid_ = pid;
  dirty_ = true;
  last_state_.clear();
  last_plan_digest_.clear();
}

void AutosaveController::start() {
  finished_ = false;
  timer_.start();
}

void AutosaveController::stop() { timer_.stop(); }

void AutosaveController::removeOwnPlanCopies(const QString& keep) {
  const QDir dir(folder_);
  for (const QString& name :
       dir.entryList({QString("session-%1-*.plan.json").arg(pid_)}, QDir::Files)) {
    const QString path = dir.absoluteFilePath(name);
    if (path != keep) QFile::remove(path);
  }
}

bool AutosaveController::tick() {
  if (finished_ || !dirty_) return false;
  dirty_ = false;
  try {
    const bool approved_plan = plans_.hasPlan() && plans_.isApproved() &&
                               plans_.state() != PlanController::State::Executed;
    const bool worth_saving = workcell_.hasScene() && (relations_.stepCount() > 0 || approved_plan);
    if (!worth_saving) {
      // Nothing a restore would bring back: no stale offer after a crash either.
      if (!last_state_.isEmpty() || QFileInfo::exists(recoveryFile())) {
        removeFile(recoveryFile());
        removeOwnPlanCopies();
      }
      last_state_.clear();
      last_plan_digest_.clear();
      return false;
    }

    QJsonObject doc;
    doc["format"] = kFormat;
    doc["pid"] = static_cast<double>(pid_);
    doc["boot_id"] = bootId();
    // The start time only identifies this very process; a pid set by a test has none.
    doc["process_start"] =
        static_cast<double>(pid_ == static_cast<qint64>(::getpid()) ? processStartTicks(pid_) : 0);
    doc["scene"] = QFileInfo(workcell_.scenePath()).absoluteFilePath();
    doc["mode"] = toString(modes_.mode());
    const Task& task = relations_.task();
    QJsonValue task_value = QJsonValue::Null;
    if (!task.steps.empty()) {
      // The task as the core writes it, kept only when the core can read it back (a step whose
      // parts are chosen but has no relation yet is kept as part_a / part_b below).
      const std::string text = taskToJson(task);
      bool readable = true;
      try {
        (void)parseTask(text, "autosave");
      } catch (const std::exception&) {
        readable = false;
      }
      if (readable) task_value = QJsonDocument::fromJson(QByteArray::fromStdString(text)).object();
    }
    doc["task"] = task_value;
    doc["task_path"] = relations_.taskPath();
    doc["task_modified"] = relations_.isModified();
    doc["current_step"] = relations_.currentStep();
    doc["part_a"] = relations_.partA();
    doc["part_b"] = relations_.partB();
    QString plan_copy;
    if (approved_plan) {
      const Plan& plan = plans_.plan();
      const QString digest = qs(planDigest(plan));
      plan_copy = planCopyPath(digest);
      // The copy is written before the recovery file names it, under a name of its own digest,
      // so the file never points at a missing or another plan.
      if (digest != last_plan_digest_ || !QFileInfo::exists(plan_copy)) {
        QDir().mkpath(folder_);
        savePlan(plan, plan_copy.toStdString());
        last_plan_digest_ = digest;
      }
      QJsonObject p;
      p["digest"] = digest;
      p["scene_fingerprint"] = qs(plan.scene_fingerprint);
      p["file"] = plan_copy;
      doc["plan"] = p;
    } else {
      doc["plan"] = QJsonValue::Null;
      last_plan_digest_.clear();
    }
    const QString state = QString::fromUtf8(QJsonDocument(doc).toJson(QJsonDocument::Compact));
    if (state == last_state_ && QFileInfo::exists(recoveryFile())) return false;
    doc["saved_at"] = QDateTime::currentDateTimeUtc().toString(Qt::ISODateWithMs);
    if (!QDir().mkpath(folder_)) {
      throw InputError(folder_.toStdString(), "", "cannot create the recovery folder");
    }
    writeFileAtomically(recoveryFile().toStdString(),
                        QJsonDocument(doc).toJson(QJsonDocument::Indented).toStdString());
    removeOwnPlanCopies(plan_copy);
    last_state_ = state;
    ++write_count_;
    if (last_write_failed_) emit statusChanged("Autosave works again");
    last_write_failed_ = false;
    emit saved(recoveryFile());
    return true;
  } catch (const std::exception& e) {
    dirty_ = true;  // try again at the next tick
    // Once per failure, not every few seconds.
    if (!last_write_failed_) {
      emit errorOccurred(QString("Autosave failed (the session is not protected against a "
                                 "crash until it works again): %1")
                             .arg(qs(e.what())));
    }
    last_write_failed_ = true;
    return false;
  }
}

bool AutosaveController::scan() {
  recovery_.reset();
  recovery_task_json_.clear();
  crashed_files_.clear();
  const QDir dir(folder_);
  if (!dir.exists()) return false;
  for (const QString& name :
       dir.entryList({QString("session-*") + kRecoverySuffix}, QDir::Files, QDir::Name)) {
    const qint64 named_pid = pidFromName(name);
    if (named_pid <= 0 || named_pid == pid_) continue;  // not ours to judge, or this session
    const QString path = dir.absoluteFilePath(name);
    RecoveryFile found;
    try {
      found = readRecoveryFile(path);
    } catch (const std::exception& e) {
      // Written atomically, a recovery file is never half written; one that does not read is
      // damaged. Its owner may still be running: leave it to it.
      if (processExists(named_pid)) continue;
      const QString aside = path + ".damaged";
      removeFile(aside);
      QFile::rename(path, aside);
      emit errorOccurred(
          QString("The recovery file %1 is damaged and was not restored (moved aside to %2): %3")
              .arg(path, QFileInfo(aside).fileName(), qs(e.what())));
      continue;
    }
    if (sessionRunning(found.info.pid, found.boot_id, found.start_ticks)) continue;
    crashed_files_ << path;
    if (!recovery_ || found.info.saved_at > recovery_->saved_at) {
      recovery_ = found.info;
      recovery_task_json_ = found.task_json;
    }
  }
  if (recovery_) {
    emit statusChanged("A session did not end cleanly and can be restored: " + recovery_->summary);
  }
  return recovery_.has_value();
}

bool AutosaveController::restoreTask(const RecoveryInfo& info, const QString& task_json,
                                     QString& note) {
  const bool empty_here = relations_.taskPath().isEmpty() && relations_.stepCount() <= 1;
  if (task_json.isEmpty()) {
    // Parts chosen, no relation stated yet.
    if (info.part_a.isEmpty() || info.part_b.isEmpty()) {
      note = "no task";
      return true;
    }
    if (!empty_here || !relations_.setParts(info.part_a, info.part_b)) {
      emit errorOccurred(
          QString("Cannot restore the choice of %1 on %2").arg(info.part_a, info.part_b));
      return false;
    }
    note = QString("%1 on %2, no relation yet").arg(info.part_a, info.part_b);
    return true;
  }
  const std::string origin = info.file.toStdString();
  const Task task = parseTask(task_json.toStdString(), origin);
  const int relations = info.relation_count;

  // 1. The task as its file still has it: open the file itself, so Save goes back to it.
  if (!info.task_path.isEmpty() && !info.task_modified && QFileInfo::exists(info.task_path)) {
    bool same = false;
    try {
      same = taskToJson(loadTask(info.task_path.toStdString())) == taskToJson(task);
    } catch (const std::exception&) {
      same = false;
    }
    if (same && relations_.loadTask(info.task_path)) {
      relations_.setCurrentStep(info.current_step);
      note = QString("task %1 (%2 relation(s))")
                 .arg(QFileInfo(info.task_path).fileName())
                 .arg(relations);
      return true;
    }
  }

  // 2. One step of face relations, nothing open here: stated again as edits, so the task is
  // untitled and changed (Save asks where) and each relation can be undone.
  bool faces_only = task.steps.size() == 1 && !task.steps[0].reference;
  if (faces_only) {
    for (const Relation& r : task.steps[0].relations)
      faces_only = faces_only && r.a.face && r.b.face;
  }
  if (faces_only && empty_here) {
    const TaskStep& step = task.steps[0];
    while (relations_.relationCount() > 0)
      relations_.removeRelation(relations_.relationCount() - 1);
    bool ok = relations_.setParts(qs(step.place), qs(step.on));
    for (const Relation& r : step.relations) {
      ok = ok && relations_.addRelationFaces(r.type, *r.a.face, *r.b.face, r.sense, r.offset);
    }
    if (!ok) {
      emit errorOccurred(QString("Cannot restore the relations of %1 on %2 in this scene")
                             .arg(qs(step.place), qs(step.on)));
      return false;
    }
    note =
        QString("%1 relation(s) placing %2 on %3").arg(relations).arg(qs(step.place), qs(step.on));
    note += info.task_path.isEmpty()
                ? QString(", untitled: save the task to keep them")
                : QString(", changed since %1: Save task as to write them there")
                      .arg(QFileInfo(info.task_path).fileName());
    return true;
  }

  // 3. Anything else (several steps, features given by point and normal, a reference pose):
  // the task goes into a file of its own, kept after this session, and is opened from there.
  const QString stem = info.task_path.isEmpty()
                           ? QString("untitled")
                           : QFileInfo(info.task_path).fileName().remove(".task.json");
  const QString copy = QDir(folder_).absoluteFilePath(
      QString("recovered/%1-%2.task.json")
          .arg(stem, info.saved_at.toLocalTime().toString("yyyyMMdd-hhmmss")));
  try {
    QDir().mkpath(QFileInfo(copy).absolutePath());
    saveTask(task, copy.toStdString());
  } catch (const std::exception& e) {
    emit errorOccurred(QString("Cannot restore the task: %1").arg(qs(e.what())));
    return false;
  }
  if (!relations_.loadTask(copy)) return false;
  relations_.setCurrentStep(info.current_step);
  note = QString(
             "%1 relation(s) in %2 step(s), restored into %3 (Save task as to put it "
             "elsewhere)")
             .arg(relations)
             .arg(task.steps.size())
             .arg(copy);
  return true;
}

bool AutosaveController::restore() {
  if (!recovery_) {
    emit errorOccurred("Nothing to restore: no session ended without a clean exit");
    return false;
  }
  const RecoveryInfo info = *recovery_;
  const QString task_json = recovery_task_json_;
  const QString when = info.saved_at.toLocalTime().toString("yyyy-MM-dd hh:mm:ss");
  if (!workcell_.loadScene(info.scene_path)) {
    emit errorOccurred(QString("Cannot restore the session saved %1: its scene %2 cannot be "
                               "loaded (the recovery file %3 is kept; Discard drops it)")
                           .arg(when, info.scene_path, info.file));
    return false;
  }
  // The window does this on sceneLoaded too; a controller used without one needs it here.
  relations_.setScene(workcell_.scene());
  plans_.setWorld(workcell_.scene());

  QStringList notes;
  QString task_note;
  try {
    if (!restoreTask(info, task_json, task_note)) task_note = "the task could not be restored";
  } catch (const std::exception& e) {
    emit errorOccurred(QString("Cannot restore the task: %1").arg(qs(e.what())));
    task_note = "the task could not be restored";
  }
  notes << task_note;
  modes_.setMode(info.mode);
  notes << QString("%1 mode").arg(modeLabel(info.mode).toLower());

  if (!info.plan_digest.isEmpty()) {
    // Never approved again here: the operator approves what is on the screen now, not what a
    // crashed session approved, even when the plan and its world are unchanged.
    try {
      const Plan plan = loadPlan(info.plan_file.toStdString());
      if (qs(planDigest(plan)) != info.plan_digest) {
        throw InputError(info.plan_file.toStdString(), "",
                         "is not the approved plan (its digest differs)");
      }
      const bool same_world = plan.scene_fingerprint == sceneFingerprint(workcell_.scene());
      if (plans_.setPlan(workcell_.scene(), plan)) {
        notes << (same_world ? QString("the approved plan is loaded for preview, NOT approved: "
                                       "approve it again before executing")
                             : QString("the approved plan is loaded for preview only: the world "
                                       "has changed since it was made, plan again"));
      }
    } catch (const std::exception& e) {
      emit errorOccurred(QString("Cannot restore the approved plan: %1").arg(qs(e.what())));
      notes << "the approved plan could not be restored";
    }
  }

  removeCrashedFiles();
  dirty_ = true;
  emit statusChanged(QString("Restored the session saved %1: %2; %3")
                         .arg(when, QFileInfo(info.scene_path).fileName(), notes.join("; ")));
  emit restored();
  return true;
}

void AutosaveController::removeCrashedFiles() {
  const QDir dir(folder_);
  for (const QString& path : crashed_files_) {
    QFile::remove(path);
    const qint64 pid = pidFromName(QFileInfo(path).fileName());
    for (const QString& name :
         dir.entryList({QString("session-%1-*.plan.json").arg(pid)}, QDir::Files))
      QFile::remove(dir.absoluteFilePath(name));
  }
  crashed_files_.clear();
  recovery_.reset();
  recovery_task_json_.clear();
}

void AutosaveController::discard() {
  if (!recovery_) return;
  const QString summary = recovery_->summary;
  removeCrashedFiles();
  emit statusChanged("Discarded the session that did not end cleanly: " + summary);
}

void AutosaveController::cleanExit() {
  stop();
  finished_ = true;
  removeFile(recoveryFile());
  removeOwnPlanCopies();
  last_state_.clear();
  last_plan_digest_.clear();
}

}  // namespace handey
