#pragma once
// The task half of the task and plan dock: parts A and B, the step, the picked faces, Against /
// Parallel / Coplanar with a default sense and offset, the relations in words with an edit row
// and a context menu, the solver's verdict. Binds RelationController to widgets; no behaviour
// of its own.

#include <QGroupBox>

class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QListWidget;
class QMenu;
class QPushButton;

namespace handey {

class RelationActions;
class RelationController;
class WorkcellController;

class TaskEditor : public QGroupBox {
  Q_OBJECT

 public:
  /// `actions` are the relation commands its buttons trigger (the window's menus share them).
  TaskEditor(WorkcellController& workcell, RelationController& relations, RelationActions& actions,
             QWidget* parent = nullptr);

  QComboBox& partABox() { return *part_a_; }
  QComboBox& partBBox() { return *part_b_; }
  QComboBox& stepBox() { return *step_box_; }
  QLabel& picksLabel() { return *picks_label_; }
  QPushButton& clearPicksButton() { return *clear_picks_; }
  QComboBox& defaultSenseBox() { return *default_sense_; }
  QDoubleSpinBox& defaultOffsetBox() { return *default_offset_; }
  QListWidget& relationList() { return *list_; }
  QComboBox& editTypeBox() { return *edit_type_; }
  QComboBox& editSenseBox() { return *edit_sense_; }
  QDoubleSpinBox& editOffsetBox() { return *edit_offset_; }
  QLabel& solveLabel() { return *solve_label_; }
  /// A context menu for relation `row` (type, sense, offset, delete); the caller owns it.
  QMenu* relationMenu(int row, QWidget* parent = nullptr);

 public slots:
  void openTaskDialog();

 signals:
  /// The relations were shown anew (after any change of them, the parts or the scene): what
  /// depends on how many there are (the Plan button) looks again.
  void relationsShown();

 private:
  void connectTask();
  void refillParts();
  void refreshRelations();
  void refreshPicks();
  void refreshEditRow();
  int selectedRelation() const;

  WorkcellController& workcell_;
  RelationController& relations_;
  RelationActions* actions_ = nullptr;

  QComboBox* part_a_ = nullptr;
  QComboBox* part_b_ = nullptr;
  QComboBox* step_box_ = nullptr;
  QLabel* step_label_ = nullptr;
  QLabel* picks_label_ = nullptr;
  QPushButton* clear_picks_ = nullptr;
  QComboBox* default_sense_ = nullptr;
  QDoubleSpinBox* default_offset_ = nullptr;
  QListWidget* list_ = nullptr;
  QComboBox* edit_type_ = nullptr;
  QComboBox* edit_sense_ = nullptr;
  QDoubleSpinBox* edit_offset_ = nullptr;
  QLabel* solve_label_ = nullptr;
};

}  // namespace handey
