#pragma once
// The relations panel's logic: the task step being stated (place A on B
// with relations), the faces the operator picked, add / edit / delete with undo and redo, and
// a re-solve after every change so the view can show A's final place, the free degrees of
// freedom or the conflict. Nothing throws out of this class into the Qt event loop.

#include <QMetaType>
#include <QObject>
#include <QString>
#include <QStringList>
#include <optional>
#include <string>
#include <vector>

#include "core/relations/relation.hpp"
#include "core/relations/relation_solver.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// What the solver made of the current step, in a form the panel and the 3-D view can show.
struct StepSolution {
  enum class Status {
    None,              ///< nothing to solve: no scene, no parts or no relations yet
    Ok,                ///< A's pose is fully determined
    Underconstrained,  ///< A's pose is chosen nearest the reference; free_dof says what moves
    Inconsistent,      ///< the relations in `conflicts` cannot hold together, see `reason`
    Error,             ///< the step cannot be solved at all (bad model, bad feature), see `reason`
  };
  Status status = Status::None;
  Pose a_world = Pose::Identity();  ///< A's final pose in the world (Ok, Underconstrained)
  Pose a_rel = Pose::Identity();    ///< A's final pose in B's frame
  std::vector<FreeDof> free_dof;    ///< axes in B's frame
  std::vector<int> conflicts;       ///< relation indices (Inconsistent)
  QString reason;                   ///< the conflict or the error in words
  QString summary;                  ///< one line for the status area
  QStringList free_dof_text;        ///< "translation along (0, 1, 0)", ...
  SolveReport report;               ///< everything the solver said
};
const char* toString(StepSolution::Status status);

class RelationController : public QObject {
  Q_OBJECT

 public:
  explicit RelationController(QObject* parent = nullptr);
  ~RelationController() override;

  // --- state ---
  bool hasScene() const { return scene_.has_value(); }
  /// The task being stated: every step of a loaded task, the current one edited.
  const Task& task() const { return task_; }
  /// Same as task(), for saving elsewhere.
  Task toTask() const { return task_; }
  int currentStep() const { return step_; }
  int stepCount() const { return static_cast<int>(task_.steps.size()); }
  QString partA() const;
  QString partB() const;
  /// The relations of the current step.
  const std::vector<Relation>& relations() const;
  int relationCount() const { return static_cast<int>(relations().size()); }
  /// "face 3 of A against face 1 of B"; "" for an index out of range.
  QString describe(int index) const;
  QStringList descriptions() const;
  /// Faces picked and not yet used by addRelation (std::nullopt: none).
  std::optional<int> pickedFaceA() const { return picked_a_; }
  std::optional<int> pickedFaceB() const { return picked_b_; }
  const StepSolution& solution() const { return solution_; }
  /// Path of the task file last loaded or saved ("" if none).
  const QString& taskPath() const { return task_path_; }
  /// True when the task differs from the file last loaded or saved.
  bool isModified() const { return modified_; }

  bool canUndo() const { return !undo_.empty(); }
  bool canRedo() const { return !redo_.empty(); }
  /// What undo / redo would do, e.g. "add relation" ("" when nothing).
  QString undoText() const;
  QString redoText() const;

 public slots:
  /// Sets the world the relations are solved in (copied) and re-solves. The task, the history
  /// and the picks are kept, except picks of faces the new parts do not have.
  void setScene(const handey::Scene& scene);
  /// Chooses the part to place (a body of role part) and the sub-assembly it goes on (any
  /// body but clutter). Undoable. Rejected (errorOccurred, nothing changes) for unknown
  /// bodies, the wrong roles, A == B, or relations naming faces the new parts do not have.
  bool setParts(const QString& part_a, const QString& part_b);
  /// Makes another step of a loaded task the current one (not an edit: no undo entry).
  bool setCurrentStep(int index);

  /// The operator clicked face `face` of body `part` (A or B of the current step).
  /// Rejected (errorOccurred, nothing changes) for another body or a face it does not have.
  bool setPickedFace(const QString& part, int face);
  void clearPicks();

  /// Adds a relation between the picked faces and clears the picks. `sense` is for
  /// Parallel, `offset` (m) for Against and Coplanar. Rejected without both picks.
  bool addRelation(handey::RelationType type, handey::Sense sense = handey::Sense::Either,
                   double offset = 0.0);
  /// Adds a relation given in full (its features by face index); validated like the picks.
  bool addRelationFaces(handey::RelationType type, int face_a, int face_b,
                        handey::Sense sense = handey::Sense::Either, double offset = 0.0);
  /// Replaces relation `index` (type, sense, faces, offset). Rejected for an index out of
  /// range or faces the parts do not have.
  bool editRelation(int index, handey::RelationType type, handey::Sense sense, int face_a,
                    int face_b, double offset = 0.0);
  bool setRelationType(int index, handey::RelationType type);
  bool setRelationSense(int index, handey::Sense sense);
  bool setRelationFaces(int index, int face_a, int face_b);
  /// The offset (m) of an against or coplanar relation; rejected for a parallel one.
  bool setRelationOffset(int index, double offset);
  bool removeRelation(int index);

  bool undo();
  bool redo();

  /// Solves the current step again and emits solved() (called after every change).
  void solve();

  /// Reads a task file; on any error (unreadable, malformed, unknown part or face in the
  /// current scene) emits errorOccurred naming the file and changes nothing. Clears the
  /// history: loading is not an edit.
  bool loadTask(const QString& path);
  /// Writes the task atomically. Rejected (errorOccurred naming the file) for a step without
  /// parts or relations, or when the file cannot be written.
  bool saveTask(const QString& path);

 signals:
  /// After every change of the current step's relations or parts (also undo, redo, load).
  void relationsChanged();
  /// After every solve.
  void solved(const handey::StepSolution& solution);
  void pickChanged();
  /// canUndo(), canRedo() or their texts may have changed.
  void historyChanged();
  void taskLoaded(const QString& path);
  void taskSaved(const QString& path);
  /// A routine message for the status bar and the log.
  void statusChanged(const QString& message);
  /// A rejected action or a failure the operator must see; the state is unchanged.
  void errorOccurred(const QString& message);

 private:
  struct Snapshot {
    Task task;
    int step = 0;
    std::string label;  ///< what the change after this snapshot did
  };

  const TaskStep* stepOrNull() const;
  /// Face count of a body in the scene, or -1 when unknown.
  int faceCount(const std::string& body) const;
  /// "" when both faces exist on the current step's parts, else why not.
  QString checkFaces(int face_a, int face_b) const;
  /// Records the state before a change for undo, applies `task`, re-solves.
  void commit(Task task, const std::string& label);
  void restore(const Snapshot& snapshot);
  void dropInvalidPicks();
  void reject(const QString& message);

  std::optional<Scene> scene_;
  Task task_;
  int step_ = 0;
  std::optional<int> picked_a_;
  std::optional<int> picked_b_;
  std::vector<Snapshot> undo_;
  std::vector<Snapshot> redo_;
  StepSolution solution_;
  QString task_path_;
  bool modified_ = false;
};

}  // namespace handey

Q_DECLARE_METATYPE(handey::StepSolution)
