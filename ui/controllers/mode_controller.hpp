#pragma once
// The workstation's operating mode: autonomous (plan, preview, approve,
// execute), partially automatic and monitoring (teleoperation), and
// what the autonomous mode still needs before the robot can move.

#include <QMetaType>
#include <QObject>
#include <QString>
#include <QStringList>
#include <optional>

namespace handey {

class PlanController;
class RelationController;

enum class OperatingMode { Autonomous, PartiallyAutomatic, Monitoring };
/// "autonomous", "partially_automatic", "monitoring": the key kept in the settings.
const char* toString(OperatingMode mode);
std::optional<OperatingMode> operatingModeFromString(const QString& text);
/// "Autonomous", "Partially automatic", "Monitoring".
QString modeLabel(OperatingMode mode);

/// What the autonomous mode needs, each item true once it holds, and the next action in words.
struct AutonomousReadiness {
  bool scene = false;       ///< a workcell is loaded
  bool task = false;        ///< the parts and at least one relation are stated
  bool solved = false;      ///< the relations place A (fully or with free degrees of freedom)
  bool planned = false;     ///< an ok plan exists
  bool approved = false;    ///< the operator approved it
  bool executable = false;  ///< approved and not stale: Execute would run
  bool executed = false;    ///< the plan ran on the simulated robot
  QString next;             ///< "Choose the parts A and B", ..., "Execute the plan"
};

class ModeController : public QObject {
  Q_OBJECT

 public:
  explicit ModeController(QObject* parent = nullptr);

  OperatingMode mode() const { return mode_; }

  /// The autonomous mode's checklist from the relation and plan panels' state.
  static AutonomousReadiness readiness(bool has_scene, const RelationController& relations,
                                       const PlanController& plans);

 public slots:
  void setMode(handey::OperatingMode mode);
  /// Sets the mode from its key (toString); rejects (errorOccurred) an unknown key.
  bool setModeByName(const QString& name);

 signals:
  void modeChanged(handey::OperatingMode mode);
  void statusChanged(const QString& message);
  void errorOccurred(const QString& message);

 private:
  OperatingMode mode_ = OperatingMode::Autonomous;
};

}  // namespace handey

Q_DECLARE_METATYPE(handey::OperatingMode)
