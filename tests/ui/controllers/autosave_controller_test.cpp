// AutosaveController: the session written only when it changed; a crashed
// session (its recovery file left by a process that is gone) found by a second controller
// over the same folder and restored (scene, relations, parts, mode; an approved plan for
// preview, never approved again); a clean exit removes the files; a damaged recovery file is
// reported and set aside; a running session's file is left alone.

#include "ui/controllers/autosave_controller.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <QApplication>
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QSignalSpy>
#include <memory>

#include "core/common/atomic_file.hpp"
#include "core/exec/execute.hpp"
#include "core/task/plan.hpp"
#include "core/task/task.hpp"
#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/mode_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

constexpr int kWaitMs = 120000;  // guards against a hang only

void ensureApp() {
  test::qtApp();
  qRegisterMetaType<handey::ExecutionReport>("handey::ExecutionReport");
}

// The id of a process that has exited and been reaped: a session that crashed.
qint64 deadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

QString figure1Scene() {
  return QString::fromStdString(test::modelPath("scenes/figure1.scene.json"));
}
QString figure1Task() { return QString::fromStdString(test::modelPath("tasks/figure1.task.json")); }

QJsonObject readJson(const QString& path) {
  QFile file(path);
  EXPECT_TRUE(file.open(QIODevice::ReadOnly)) << path.toStdString();
  return QJsonDocument::fromJson(file.readAll()).object();
}

// One workstation session without a window: the four controllers wired as the window does.
struct Session {
  explicit Session(const QString& folder) : autosave(workcell, relations, plans, modes, folder) {
    QObject::connect(&workcell, &WorkcellController::sceneLoaded, [this] {
      relations.setScene(workcell.scene());
      plans.setWorld(workcell.scene());
    });
  }
  void openFigure1() { ASSERT_TRUE(workcell.loadScene(figure1Scene())); }
  // The Figure-2 relations stated by hand (an untitled task).
  void stateFigure2() {
    ASSERT_TRUE(relations.setParts("A", "B"));
    ASSERT_TRUE(relations.addRelationFaces(RelationType::Against, 0, 0));
    ASSERT_TRUE(relations.addRelationFaces(RelationType::Against, 8, 1));
    ASSERT_TRUE(relations.addRelationFaces(RelationType::Parallel, 5, 2, Sense::Same));
    ASSERT_TRUE(relations.addRelationFaces(RelationType::Against, 9, 3, Sense::Either, 0.002));
  }

  WorkcellController workcell;
  RelationController relations;
  PlanController plans;
  ModeController modes;
  AutosaveController autosave;
};

TEST(AutosaveController, WritesTheSessionOnlyWhenSomethingChanged) {
  ensureApp();
  const QString dir = QString::fromStdString(test::tempDir());
  Session s(dir);
  EXPECT_EQ(s.autosave.interval(), AutosaveController::kDefaultIntervalMs);
  s.autosave.setInterval(50);
  EXPECT_EQ(s.autosave.interval(), 50);
  s.openFigure1();
  // A scene and nothing stated yet: nothing a restore would bring back.
  EXPECT_FALSE(s.autosave.tick());
  EXPECT_FALSE(QFileInfo::exists(s.autosave.recoveryFile()));

  QSignalSpy saved(&s.autosave, &AutosaveController::saved);
  s.stateFigure2();
  ASSERT_TRUE(s.autosave.tick());
  ASSERT_EQ(saved.size(), 1);
  EXPECT_EQ(saved.at(0).at(0).toString(), s.autosave.recoveryFile());
  EXPECT_TRUE(s.autosave.recoveryFile().startsWith(QDir(dir).absolutePath()));
  QJsonObject doc = readJson(s.autosave.recoveryFile());
  EXPECT_EQ(doc["format"].toString(), "handey-recovery/1");
  EXPECT_EQ(doc["pid"].toVariant().toLongLong(), static_cast<qint64>(::getpid()));
  EXPECT_TRUE(QDateTime::fromString(doc["saved_at"].toString(), Qt::ISODateWithMs).isValid());
  EXPECT_EQ(doc["scene"].toString(), QFileInfo(figure1Scene()).absoluteFilePath());
  EXPECT_EQ(doc["mode"].toString(), "autonomous");
  EXPECT_EQ(doc["part_a"].toString(), "A");
  EXPECT_EQ(doc["part_b"].toString(), "B");
  EXPECT_TRUE(doc["task_modified"].toBool());
  EXPECT_TRUE(doc["plan"].isNull());
  // The task as the core writes it, read back by the core's own reader.
  const QByteArray task_text = QJsonDocument(doc["task"].toObject()).toJson();
  const Task back = parseTask(task_text.toStdString(), "recovery");
  EXPECT_EQ(taskToJson(back), taskToJson(s.relations.task()));
  ASSERT_EQ(back.steps.size(), 1u);
  EXPECT_EQ(back.steps[0].relations.size(), 4u);

  // Nothing changed: no write, even when ticked again and again.
  EXPECT_FALSE(s.autosave.tick());
  EXPECT_FALSE(s.autosave.tick());
  EXPECT_EQ(s.autosave.writeCount(), 1);
  // A signal that changes nothing a restore needs (the same world again) writes nothing.
  s.plans.setWorld(s.workcell.scene());
  EXPECT_FALSE(s.autosave.tick());
  EXPECT_EQ(s.autosave.writeCount(), 1);

  s.modes.setMode(OperatingMode::Monitoring);
  ASSERT_TRUE(s.autosave.tick());
  EXPECT_EQ(readJson(s.autosave.recoveryFile())["mode"].toString(), "monitoring");
  ASSERT_TRUE(s.relations.removeRelation(3));
  ASSERT_TRUE(s.autosave.tick());
  const QJsonObject task = readJson(s.autosave.recoveryFile())["task"].toObject();
  EXPECT_EQ(task["steps"].toArray()[0].toObject()["relations"].toArray().size(), 3);
  EXPECT_EQ(s.autosave.writeCount(), 3);
  // Only the recovery file in the folder: no temporary left behind.
  EXPECT_EQ(QDir(dir).entryList(QDir::Files),
            QStringList{QFileInfo(s.autosave.recoveryFile()).fileName()});
}

TEST(AutosaveController, ACrashedSessionIsFoundAndItsRelationsAndModeRestored) {
  ensureApp();
  const QString dir = QString::fromStdString(test::tempDir());
  const qint64 crashed = deadPid();
  Task stated;
  {
    Session first(dir);
    first.autosave.setProcessId(crashed);
    first.openFigure1();
    first.stateFigure2();
    ASSERT_TRUE(first.relations.setCurrentStep(0));
    first.modes.setMode(OperatingMode::PartiallyAutomatic);
    ASSERT_TRUE(first.autosave.tick());
    stated = first.relations.task();
    // The session "crashes": its controllers go away without cleanExit().
  }
  const QString left = QDir(dir).absoluteFilePath(QString("session-%1.recovery.json").arg(crashed));
  ASSERT_TRUE(QFileInfo::exists(left));

  Session second(dir);
  QSignalSpy status(&second.autosave, &AutosaveController::statusChanged);
  QSignalSpy errors(&second.autosave, &AutosaveController::errorOccurred);
  EXPECT_FALSE(second.autosave.hasRecovery());  // not before scan()
  ASSERT_TRUE(second.autosave.scan());
  ASSERT_TRUE(second.autosave.hasRecovery());
  const RecoveryInfo& info = second.autosave.recoveryInfo();
  EXPECT_EQ(info.pid, crashed);
  EXPECT_EQ(info.file, left);
  EXPECT_EQ(info.relation_count, 4);
  EXPECT_EQ(info.part_a, "A");
  EXPECT_EQ(info.part_b, "B");
  EXPECT_EQ(info.mode, OperatingMode::PartiallyAutomatic);
  EXPECT_TRUE(info.task_path.isEmpty());
  EXPECT_TRUE(info.summary.contains("figure1.scene.json")) << info.summary.toStdString();
  EXPECT_TRUE(info.summary.contains("4 relation(s)")) << info.summary.toStdString();
  ASSERT_FALSE(status.isEmpty());
  EXPECT_TRUE(status.last().at(0).toString().contains("can be restored"));

  QSignalSpy restored(&second.autosave, &AutosaveController::restored);
  ASSERT_TRUE(second.autosave.restore());
  EXPECT_EQ(restored.size(), 1);
  EXPECT_TRUE(errors.isEmpty()) << errors.first().at(0).toString().toStdString();
  ASSERT_TRUE(second.workcell.hasScene());
  EXPECT_EQ(QFileInfo(second.workcell.scenePath()).absoluteFilePath(),
            QFileInfo(figure1Scene()).absoluteFilePath());
  EXPECT_EQ(second.relations.partA(), "A");
  EXPECT_EQ(second.relations.partB(), "B");
  ASSERT_EQ(second.relations.relationCount(), 4);
  EXPECT_EQ(taskToJson(second.relations.task()), taskToJson(stated));
  EXPECT_DOUBLE_EQ(second.relations.relations()[3].offset, 0.002);
  // An untitled task stays untitled and changed: Save asks where, nothing is overwritten.
  EXPECT_TRUE(second.relations.taskPath().isEmpty());
  EXPECT_TRUE(second.relations.isModified());
  EXPECT_EQ(second.relations.solution().status, StepSolution::Status::Ok);
  EXPECT_EQ(second.modes.mode(), OperatingMode::PartiallyAutomatic);
  EXPECT_TRUE(status.last().at(0).toString().contains("Restored"))
      << status.last().at(0).toString().toStdString();

  // Consumed: the crashed session's file is gone and is not offered again.
  EXPECT_FALSE(QFileInfo::exists(left));
  EXPECT_FALSE(second.autosave.hasRecovery());
  EXPECT_FALSE(second.autosave.scan());
  // The restored work is now protected by this session's own file.
  ASSERT_TRUE(second.autosave.tick());
  EXPECT_EQ(readJson(second.autosave.recoveryFile())["mode"].toString(), "partially_automatic");
}

TEST(AutosaveController, AnUnchangedTaskFileIsReopenedFromItsFile) {
  ensureApp();
  const QString dir = QString::fromStdString(test::tempDir());
  const qint64 crashed = deadPid();
  {
    Session first(dir);
    first.autosave.setProcessId(crashed);
    first.openFigure1();
    ASSERT_TRUE(first.relations.loadTask(figure1Task()));
    ASSERT_TRUE(first.autosave.tick());
  }
  Session second(dir);
  ASSERT_TRUE(second.autosave.scan());
  EXPECT_FALSE(second.autosave.recoveryInfo().task_modified);
  ASSERT_TRUE(second.autosave.restore());
  EXPECT_EQ(second.relations.taskPath(), QFileInfo(figure1Task()).absoluteFilePath());
  EXPECT_FALSE(second.relations.isModified());
  EXPECT_EQ(second.relations.relationCount(), 4);
}

TEST(AutosaveController, ATaskTheEditsCannotStateAgainIsRestoredIntoAFileOfItsOwn) {
  ensureApp();
  const QString dir = QString::fromStdString(test::tempDir());
  const qint64 crashed = deadPid();
  Task stated;
  {
    Session first(dir);
    first.autosave.setProcessId(crashed);
    first.openFigure1();
    // Features given by point and normal, then changed: not re-creatable by face picks.
    ASSERT_TRUE(first.relations.loadTask(
        QString::fromStdString(test::modelPath("tasks/figure1_points.task.json"))));
    ASSERT_TRUE(first.relations.setRelationOffset(0, 0.001));
    ASSERT_TRUE(first.autosave.tick());
    stated = first.relations.task();
  }
  Session second(dir);
  ASSERT_TRUE(second.autosave.scan());
  ASSERT_TRUE(second.autosave.restore());
  EXPECT_TRUE(second.relations.taskPath().startsWith(QDir(dir).absoluteFilePath("recovered/")))
      << second.relations.taskPath().toStdString();
  EXPECT_TRUE(QFileInfo::exists(second.relations.taskPath()));
  EXPECT_EQ(second.relations.relationCount(), static_cast<int>(stated.steps[0].relations.size()));
  EXPECT_DOUBLE_EQ(second.relations.relations()[0].offset, 0.001);
  // The copy outlives the session: a clean exit does not remove it.
  const QString copy = second.relations.taskPath();
  second.autosave.cleanExit();
  EXPECT_TRUE(QFileInfo::exists(copy));
}

TEST(AutosaveController, AnApprovedPlanComesBackForPreviewButMustBeApprovedAgain) {
  ensureApp();
  const QString dir = QString::fromStdString(test::tempDir());
  const qint64 crashed = deadPid();
  std::string digest;
  {
    Session first(dir);
    first.autosave.setProcessId(crashed);
    first.openFigure1();
    ASSERT_TRUE(first.relations.loadTask(figure1Task()));
    QSignalSpy planned(&first.plans, &PlanController::planned);
    ASSERT_TRUE(first.plans.plan(first.workcell.scene(), first.relations.toTask()));
    ASSERT_TRUE(planned.wait(kWaitMs));
    ASSERT_TRUE(planned.last().at(0).toBool()) << first.plans.plan().failure_reason;
    ASSERT_TRUE(first.autosave.tick());
    EXPECT_TRUE(readJson(first.autosave.recoveryFile())["plan"].isNull());  // not approved yet
    ASSERT_TRUE(first.plans.approve());
    ASSERT_TRUE(first.autosave.tick());
    digest = planDigest(first.plans.plan());
    const QJsonObject plan = readJson(first.autosave.recoveryFile())["plan"].toObject();
    EXPECT_EQ(plan["digest"].toString().toStdString(), digest);
    EXPECT_EQ(plan["scene_fingerprint"].toString().toStdString(),
              first.plans.plan().scene_fingerprint);
    // The copy beside the recovery file is the approved plan, byte for byte in content.
    ASSERT_TRUE(QFileInfo(plan["file"].toString()).absolutePath() == QDir(dir).absolutePath());
    EXPECT_EQ(planDigest(loadPlan(plan["file"].toString().toStdString())), digest);
  }
  Session second(dir);
  ASSERT_TRUE(second.autosave.scan());
  EXPECT_EQ(second.autosave.recoveryInfo().plan_digest.toStdString(), digest);
  QSignalSpy status(&second.autosave, &AutosaveController::statusChanged);
  ASSERT_TRUE(second.autosave.restore());
  ASSERT_TRUE(second.plans.hasPlan());
  EXPECT_EQ(planDigest(second.plans.plan()), digest);
  // Same plan, same world: still not approved, and Execute is refused until it is.
  EXPECT_FALSE(second.plans.isStale());
  EXPECT_FALSE(second.plans.isApproved());
  EXPECT_EQ(second.plans.state(), PlanController::State::Planned);
  EXPECT_FALSE(second.plans.canExecute());
  ASSERT_FALSE(status.isEmpty());
  EXPECT_TRUE(status.last().at(0).toString().contains("approve it again"))
      << status.last().at(0).toString().toStdString();
  // The crashed session's plan copy went with its recovery file.
  EXPECT_TRUE(QDir(dir).entryList({QString("session-%1-*").arg(crashed)}, QDir::Files).isEmpty());
  // Approved again in this session: its own copy, removed with its file at a clean exit.
  ASSERT_TRUE(second.plans.approve());
  ASSERT_TRUE(second.autosave.tick());
  const QString own_copy =
      readJson(second.autosave.recoveryFile())["plan"].toObject()["file"].toString();
  EXPECT_TRUE(QFileInfo::exists(own_copy));
  second.autosave.cleanExit();
  EXPECT_FALSE(QFileInfo::exists(own_copy));
  EXPECT_TRUE(QDir(dir).entryList(QDir::Files).isEmpty());
}

TEST(AutosaveController, ACleanExitRemovesTheRecoveryFile) {
  ensureApp();
  const QString dir = QString::fromStdString(test::tempDir());
  Session s(dir);
  s.openFigure1();
  s.stateFigure2();
  ASSERT_TRUE(s.autosave.tick());
  ASSERT_TRUE(QFileInfo::exists(s.autosave.recoveryFile()));
  s.autosave.cleanExit();
  EXPECT_FALSE(QFileInfo::exists(s.autosave.recoveryFile()));
  EXPECT_TRUE(QDir(dir).entryList(QDir::Files).isEmpty());
  // Nothing is written after the exit, whatever changes.
  s.modes.setMode(OperatingMode::Monitoring);
  EXPECT_FALSE(s.autosave.tick());
  EXPECT_FALSE(QFileInfo::exists(s.autosave.recoveryFile()));
  // And a later session finds nothing to restore.
  Session next(dir);
  EXPECT_FALSE(next.autosave.scan());
}

TEST(AutosaveController, DiscardDropsACrashedSession) {
  ensureApp();
  const QString dir = QString::fromStdString(test::tempDir());
  const qint64 crashed = deadPid();
  Session first(dir);
  first.autosave.setProcessId(crashed);
  first.openFigure1();
  first.stateFigure2();
  ASSERT_TRUE(first.autosave.tick());
  Session second(dir);
  ASSERT_TRUE(second.autosave.scan());
  second.autosave.discard();
  EXPECT_FALSE(second.autosave.hasRecovery());
  EXPECT_FALSE(QFileInfo::exists(first.autosave.recoveryFile()));
  EXPECT_FALSE(second.autosave.scan());
}

TEST(AutosaveController, ADamagedRecoveryFileIsReportedSetAsideAndNotRestored) {
  ensureApp();
  const QString dir = QString::fromStdString(test::tempDir());
  const qint64 crashed = deadPid();
  const QString truncated =
      QDir(dir).absoluteFilePath(QString("session-%1.recovery.json").arg(crashed));
  writeFileAtomically(truncated.toStdString(), "{\"format\": \"handey-recovery/1\", \"pid\": ");
  // Valid JSON, a bad field: the message names it.
  const qint64 other = deadPid();
  const QString bad_mode =
      QDir(dir).absoluteFilePath(QString("session-%1.recovery.json").arg(other));
  {
    Session first(dir);
    first.autosave.setProcessId(other);
    first.openFigure1();
    first.stateFigure2();
    ASSERT_TRUE(first.autosave.tick());
  }
  QJsonObject doc = readJson(bad_mode);
  doc["mode"] = "manual";
  writeFileAtomically(bad_mode.toStdString(), QJsonDocument(doc).toJson().toStdString());

  Session s(dir);
  QSignalSpy errors(&s.autosave, &AutosaveController::errorOccurred);
  EXPECT_FALSE(s.autosave.scan());
  EXPECT_FALSE(s.autosave.hasRecovery());
  ASSERT_EQ(errors.size(), 2);
  QStringList messages;
  for (const auto& e : errors) messages << e.at(0).toString();
  const QString all = messages.join("\n");
  EXPECT_TRUE(all.contains(QFileInfo(truncated).fileName() + " is damaged")) << all.toStdString();
  EXPECT_TRUE(all.contains("mode")) << all.toStdString();
  EXPECT_TRUE(all.contains("unknown mode")) << all.toStdString();
  EXPECT_FALSE(QFileInfo::exists(truncated));
  EXPECT_TRUE(QFileInfo::exists(truncated + ".damaged"));
  EXPECT_TRUE(QFileInfo::exists(bad_mode + ".damaged"));
  // Reported once: a later scan is quiet.
  EXPECT_FALSE(s.autosave.scan());
  EXPECT_EQ(errors.size(), 2);
  EXPECT_FALSE(s.autosave.restore());  // nothing to restore: an error, not a crash
}

TEST(AutosaveController, TheFileOfASessionStillRunningIsLeftAlone) {
  ensureApp();
  const QString dir = QString::fromStdString(test::tempDir());
  {
    Session running(dir);
    // Process 1 is always running: another workstation, as far as the scan can tell.
    running.autosave.setProcessId(1);
    running.openFigure1();
    running.stateFigure2();
    ASSERT_TRUE(running.autosave.tick());
  }
  Session s(dir);
  QSignalSpy errors(&s.autosave, &AutosaveController::errorOccurred);
  EXPECT_FALSE(s.autosave.scan());
  EXPECT_TRUE(errors.isEmpty());
  EXPECT_TRUE(QFileInfo::exists(QDir(dir).absoluteFilePath("session-1.recovery.json")));
}

}  // namespace
}  // namespace handey
