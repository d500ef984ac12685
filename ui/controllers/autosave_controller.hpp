#pragma once
// Autosave and crash recovery: every few seconds, and only when something
// changed, writes the operator's session (scene path, task, part choice, mode, the approved
// plan's reference) atomically to a recovery file; a clean exit removes it. At the next start
// the recovery file of a session whose process is gone can be restored or discarded.

#include <QDateTime>
#include <QObject>
#include <QString>
#include <QStringList>
#include <QTimer>
#include <optional>

#include "ui/controllers/mode_controller.hpp"

namespace handey {

class PlanController;
class RelationController;
class WorkcellController;

/// What a crashed session left, as read from its recovery file.
struct RecoveryInfo {
  QString file;        ///< the recovery file
  qint64 pid = 0;      ///< the process that wrote it (no longer running)
  QDateTime saved_at;  ///< when it was last written (UTC)
  QString scene_path;
  QString task_path;  ///< the task's file in that session ("" when untitled)
  bool task_modified = false;
  int step_count = 0;
  int current_step = 0;
  int relation_count = 0;  ///< over every step
  QString part_a;          ///< the current step's parts
  QString part_b;
  OperatingMode mode = OperatingMode::Autonomous;
  /// The approved plan's reference: its digest, the world it was made in, a copy beside the
  /// recovery file ("" when no plan was approved).
  QString plan_digest;
  QString plan_scene_fingerprint;
  QString plan_file;
  /// One line for the operator: "figure1.scene.json, 4 relations (figure1.task.json, changed),
  /// autonomous mode, an approved plan; saved 2024-05-01 12:03:04".
  QString summary;
};

class AutosaveController : public QObject {
  Q_OBJECT

 public:
  static constexpr int kDefaultIntervalMs = 5000;

  /// Autosaves the session held by the four controllers into `folder` (default: "recovery" in
  /// QStandardPaths::AppDataLocation). Nothing is written or read until start(), tick() or
  /// scan().
  AutosaveController(WorkcellController& workcell, RelationController& relations,
                     PlanController& plans, ModeController& modes, QString folder = {},
                     QObject* parent = nullptr);
  ~AutosaveController() override;

  const QString& folder() const { return folder_; }
  /// This session's recovery file (written by tick()).
  QString recoveryFile() const;
  int interval() const { return timer_.interval(); }
  /// The autosave period in milliseconds (kDefaultIntervalMs); tests call tick() instead.
  void setInterval(int ms);
  /// The process id written into the recovery file (default: this process); tests use it to
  /// leave the file of a session that "crashed".
  void setProcessId(qint64 pid);
  qint64 processId() const { return pid_; }
  /// How many times tick() wrote the recovery file.
  int writeCount() const { return write_count_; }

  /// After scan(): a crashed session's recovery file waits to be restored or discarded.
  bool hasRecovery() const { return recovery_.has_value(); }
  /// The newest crashed session found by scan(); only valid while hasRecovery().
  const RecoveryInfo& recoveryInfo() const { return *recovery_; }

 public slots:
  /// Starts autosaving every interval().
  void start();
  void stop();
  /// Writes the session now if it changed since the last write; true when it wrote. With
  /// nothing worth restoring (no task, no approved plan) the recovery file is removed.
  bool tick();
  /// Looks in folder() for recovery files of sessions whose process is gone (another running
  /// workstation's file is left alone). A damaged one is reported (errorOccurred) and moved
  /// aside to "<file>.damaged", never restored. True when one can be restored.
  bool scan();
  /// Restores the newest crashed session: loads its scene, its task (relations, parts, current
  /// step) and its mode; an approved plan is loaded for preview only, never approved again.
  /// On success the crashed sessions' files are removed. False (errorOccurred) when there is
  /// nothing to restore or the scene cannot be loaded (the recovery file is then kept).
  bool restore();
  /// Drops every crashed session's recovery file and plan copy.
  void discard();
  /// The session ends normally: stops autosaving and removes this session's files.
  void cleanExit();

 signals:
  /// The recovery file was written.
  void saved(const QString& file);
  /// A crashed session was restored (after its scene, task, mode and plan are in).
  void restored();
  void statusChanged(const QString& message);
  void errorOccurred(const QString& message);

 private:
  void markDirty() { dirty_ = true; }
  QString planCopyPath(const QString& digest) const;
  /// Removes this session's plan copies except `keep`.
  void removeOwnPlanCopies(const QString& keep = {});
  /// Restores the task part of `info`; false (errorOccurred) when it could not.
  bool restoreTask(const RecoveryInfo& info, const QString& task_json, QString& note);
  void removeCrashedFiles();

  WorkcellController& workcell_;
  RelationController& relations_;
  PlanController& plans_;
  ModeController& modes_;
  QString folder_;
  qint64 pid_ = 0;
  QTimer timer_;
  bool dirty_ = true;
  bool finished_ = false;  ///< after cleanExit(): nothing is written any more
  bool last_write_failed_ = false;
  int write_count_ = 0;
  QString last_state_;        ///< the last state written, without its timestamp
  QString last_plan_digest_;  ///< the plan copy written for it
  std::optional<RecoveryInfo> recovery_;
  QString recovery_task_json_;  ///< the crashed session's task, as the core writes it
  QStringList crashed_files_;   ///< every crashed session's recovery file found by scan()
};

}  // namespace handey
