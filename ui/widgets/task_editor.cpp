#include "ui/widgets/task_editor.hpp"

#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QLabel>
#include <QListWidget>
#include <QMenu>
#include <QPushButton>
#include <QSignalBlocker>
#include <QToolButton>
#include <QVBoxLayout>
#include <algorithm>
#include <cmath>

#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/compact_combo.hpp"
#include "ui/widgets/relation_actions.hpp"

namespace handey {
namespace {

QString none() { return QString::fromUtf8("\u2014"); }

void fillTypes(QComboBox* box) {
  box->addItem(QObject::tr("against"), static_cast<int>(RelationType::Against));
  box->addItem(QObject::tr("parallel"), static_cast<int>(RelationType::Parallel));
  box->addItem(QObject::tr("coplanar"), static_cast<int>(RelationType::Coplanar));
}

void fillSenses(QComboBox* box) {
  box->addItem(QObject::tr("either sense"), static_cast<int>(Sense::Either));
  box->addItem(QObject::tr("same sense"), static_cast<int>(Sense::Same));
  box->addItem(QObject::tr("opposite sense"), static_cast<int>(Sense::Opposite));
}

QDoubleSpinBox* offsetSpin(QWidget* parent) {
  auto* spin = new QDoubleSpinBox(parent);
  spin->setRange(-200.0, 200.0);
  spin->setDecimals(1);
  spin->setSingleStep(0.5);
  spin->setSuffix(" mm");
  return spin;
}

void selectData(QComboBox* box, int value) {
  const QSignalBlocker block(box);
  box->setCurrentIndex(std::max(0, box->findData(value)));
}

}  // namespace

TaskEditor::TaskEditor(WorkcellController& workcell, RelationController& relations,
                       RelationActions& actions, QWidget* parent)
    : QGroupBox(tr("Task"), parent),
      workcell_(workcell),
      relations_(relations),
      actions_(&actions) {
  QGroupBox* box = this;
  auto* layout = new QVBoxLayout(box);

  auto* parts = new QHBoxLayout;
  parts->addWidget(new QLabel(tr("Place"), box));
  part_a_ = compactCombo(box);
  part_a_->setToolTip(tr("Part A: the part to place (a body of role part)"));
  parts->addWidget(part_a_, 1);
  parts->addWidget(new QLabel(tr("on"), box));
  part_b_ = compactCombo(box);
  part_b_->setToolTip(tr("Part B: the sub-assembly A goes on (any modelled body)"));
  parts->addWidget(part_b_, 1);
  layout->addLayout(parts);

  auto* step_row = new QHBoxLayout;
  step_label_ = new QLabel(tr("Step"), box);
  step_box_ = compactCombo(box);
  step_box_->setToolTip(tr("The step of the task being edited (a task may place several parts)"));
  step_row->addWidget(step_label_);
  step_row->addWidget(step_box_, 1);
  layout->addLayout(step_row);

  auto* picks = new QHBoxLayout;
  picks_label_ = new QLabel(box);
  picks_label_->setObjectName("PicksLabel");
  picks_label_->setToolTip(
      tr("The faces picked in the 3-D view: click a face of A, then a face of B"));
  clear_picks_ = new QPushButton(tr("Clear"), box);
  clear_picks_->setToolTip(actions_->clearPicks()->toolTip());
  connect(clear_picks_, &QPushButton::clicked, actions_->clearPicks(), &QAction::trigger);
  picks->addWidget(new QLabel(tr("Picked"), box));
  picks->addWidget(picks_label_, 1);
  picks->addWidget(clear_picks_);
  layout->addLayout(picks);

  auto* add_row = new QHBoxLayout;
  for (QAction* action : {actions_->against(), actions_->parallel(), actions_->coplanar()}) {
    auto* button = new QToolButton(box);
    button->setDefaultAction(action);
    button->setToolButtonStyle(Qt::ToolButtonTextOnly);
    add_row->addWidget(button);
  }
  add_row->addStretch(1);
  layout->addLayout(add_row);
  auto* defaults = new QHBoxLayout;
  defaults->addWidget(new QLabel(tr("New ones:"), box));
  default_sense_ = compactCombo(box);
  fillSenses(default_sense_);
  default_sense_->setToolTip(tr("The sense a new Parallel relation gets"));
  default_offset_ = offsetSpin(box);
  default_offset_->setToolTip(
      tr("The offset a new Against or Coplanar relation gets: the gap between the planes"));
  defaults->addWidget(default_sense_, 1);
  defaults->addWidget(default_offset_, 1);
  layout->addLayout(defaults);

  list_ = new QListWidget(box);
  list_->setObjectName("RelationList");
  list_->setToolTip(
      tr("The relations of the current step, in words. Right-click to change the "
         "type, sense or offset, or to delete (Del)"));
  list_->setContextMenuPolicy(Qt::CustomContextMenu);
  list_->setSelectionMode(QAbstractItemView::SingleSelection);
  list_->setWordWrap(true);
  list_->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  list_->setResizeMode(QListView::Adjust);
  list_->setMinimumHeight(90);
  layout->addWidget(list_, 1);

  auto* edit = new QHBoxLayout;
  edit_type_ = compactCombo(box);
  fillTypes(edit_type_);
  edit_type_->setToolTip(tr("The type of the selected relation"));
  edit_sense_ = compactCombo(box);
  fillSenses(edit_sense_);
  edit_sense_->setToolTip(tr("The sense of the selected parallel relation"));
  edit_offset_ = offsetSpin(box);
  edit_offset_->setToolTip(tr("The offset of the selected against or coplanar relation"));
  edit->addWidget(new QLabel(tr("Selected:"), box));
  edit->addWidget(edit_type_, 1);
  edit->addWidget(edit_sense_, 1);
  edit->addWidget(edit_offset_, 1);
  layout->addLayout(edit);

  auto* history = new QHBoxLayout;
  auto* open = new QPushButton(tr("Open task..."), box);
  open->setToolTip(withShortcut(tr("Read a task file (*.task.json) for this workcell"),
                                QKeySequence("Ctrl+Shift+O")));
  connect(open, &QPushButton::clicked, this, &TaskEditor::openTaskDialog);
  history->addWidget(open);
  history->addStretch(1);
  for (QAction* action : {actions_->remove(), actions_->undo(), actions_->redo()}) {
    auto* button = new QToolButton(box);
    button->setDefaultAction(action);
    button->setToolButtonStyle(action == actions_->remove() ? Qt::ToolButtonTextOnly
                                                            : Qt::ToolButtonIconOnly);
    history->addWidget(button);
  }
  layout->addLayout(history);

  solve_label_ = new QLabel(tr("No task"), box);
  solve_label_->setObjectName("SolveLabel");
  solve_label_->setWordWrap(true);
  solve_label_->setToolTip(tr("What the solver makes of the relations after every change"));
  layout->addWidget(solve_label_);
  connectTask();
  refillParts();
  refreshRelations();
  refreshPicks();
}

void TaskEditor::connectTask() {
  connect(&workcell_, &WorkcellController::sceneLoaded, this, &TaskEditor::refillParts);
  const auto choose = [this] {
    const QString a = part_a_->currentData().toString();
    const QString b = part_b_->currentData().toString();
    if (!a.isEmpty() && !b.isEmpty() && (a != relations_.partA() || b != relations_.partB())) {
      if (!relations_.setParts(a, b)) refreshRelations();  // back to the parts in force
    }
  };
  connect(part_a_, QOverload<int>::of(&QComboBox::activated), this, choose);
  connect(part_b_, QOverload<int>::of(&QComboBox::activated), this, choose);
  connect(step_box_, QOverload<int>::of(&QComboBox::activated), this,
          [this](int index) { relations_.setCurrentStep(index); });
  connect(default_sense_, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this] {
    actions_->setDefaultSense(static_cast<Sense>(default_sense_->currentData().toInt()));
  });
  connect(default_offset_, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this,
          [this](double mm) { actions_->setDefaultOffset(mm / 1000.0); });

  connect(list_, &QListWidget::currentRowChanged, this, [this](int row) {
    actions_->setSelectedRelation(row);
    refreshEditRow();
  });
  connect(list_, &QWidget::customContextMenuRequested, this, [this](const QPoint& at) {
    const int row = list_->indexAt(at).row();
    if (row < 0) return;
    list_->setCurrentRow(row);
    QMenu* menu = relationMenu(row, this);
    menu->setAttribute(Qt::WA_DeleteOnClose);
    menu->popup(list_->viewport()->mapToGlobal(at));
  });
  connect(edit_type_, QOverload<int>::of(&QComboBox::activated), this, [this] {
    const int row = selectedRelation();
    if (row >= 0) {
      relations_.setRelationType(row, static_cast<RelationType>(edit_type_->currentData().toInt()));
    }
  });
  connect(edit_sense_, QOverload<int>::of(&QComboBox::activated), this, [this] {
    const int row = selectedRelation();
    if (row >= 0)
      relations_.setRelationSense(row, static_cast<Sense>(edit_sense_->currentData().toInt()));
  });
  // On editingFinished, not on every keystroke: one undo entry per edit.
  connect(edit_offset_, &QDoubleSpinBox::editingFinished, this, [this] {
    const int row = selectedRelation();
    if (row < 0 || relations_.relations()[row].type == RelationType::Parallel) return;
    const double offset = edit_offset_->value() / 1000.0;
    if (std::abs(offset - relations_.relations()[row].offset) > 1e-9) {
      relations_.setRelationOffset(row, offset);
    }
  });

  connect(&relations_, &RelationController::relationsChanged, this, &TaskEditor::refreshRelations);
  connect(&relations_, &RelationController::pickChanged, this, &TaskEditor::refreshPicks);
  connect(&relations_, &RelationController::solved, this, [this](const StepSolution& s) {
    solve_label_->setText(s.summary);
    solve_label_->setStyleSheet(s.status == StepSolution::Status::Inconsistent ||
                                        s.status == StepSolution::Status::Error
                                    ? "color: #c62828;"
                                    : "");
    // Descriptions name the faces the solver resolved (point features).
    refreshRelations();
  });
}

QMenu* TaskEditor::relationMenu(int row, QWidget* parent) {
  auto* menu = new QMenu(parent);
  if (row < 0 || row >= relations_.relationCount()) {
    actions_->addRelationActions(menu);
    return menu;
  }
  const Relation& r = relations_.relations()[row];
  QMenu* type = menu->addMenu(tr("Type"));
  type->setToolTipsVisible(true);
  for (RelationType t : {RelationType::Against, RelationType::Parallel, RelationType::Coplanar}) {
    QAction* a = type->addAction(QString::fromStdString(toString(t)), this,
                                 [this, row, t] { relations_.setRelationType(row, t); });
    a->setCheckable(true);
    a->setChecked(r.type == t);
  }
  QMenu* sense = menu->addMenu(tr("Sense"));
  sense->setEnabled(r.type == RelationType::Parallel);
  for (Sense s : {Sense::Same, Sense::Opposite, Sense::Either}) {
    QAction* a = sense->addAction(QString::fromStdString(toString(s)), this,
                                  [this, row, s] { relations_.setRelationSense(row, s); });
    a->setCheckable(true);
    a->setChecked(r.sense == s);
  }
  QAction* offset = menu->addAction(tr("Offset..."), this, [this] {
    edit_offset_->setFocus();
    edit_offset_->selectAll();
  });
  offset->setEnabled(r.type != RelationType::Parallel);
  offset->setToolTip(tr("Edit the offset in the row below the list"));
  menu->addSeparator();
  menu->addAction(tr("Delete"), this, [this, row] { relations_.removeRelation(row); })
      ->setShortcut(QKeySequence::Delete);
  return menu;
}

void TaskEditor::openTaskDialog() {
  const QString start =
      relations_.taskPath().isEmpty() ? QString() : QFileInfo(relations_.taskPath()).absolutePath();
  const QString path = QFileDialog::getOpenFileName(this, tr("Open task"), start,
                                                    tr("Tasks (*.task.json);;All files (*)"));
  if (!path.isEmpty()) relations_.loadTask(path);
}

void TaskEditor::refillParts() {
  const QSignalBlocker block_a(part_a_);
  const QSignalBlocker block_b(part_b_);
  part_a_->clear();
  part_b_->clear();
  part_a_->addItem(none(), QString());
  part_b_->addItem(none(), QString());
  if (workcell_.hasScene()) {
    for (const Body& body : workcell_.scene().bodies()) {
      const QString name = QString::fromStdString(body.name);
      if (body.role == BodyRole::Part) part_a_->addItem(name, name);
      if (body.role != BodyRole::Clutter) part_b_->addItem(name, name);
    }
  }
  refreshRelations();
}

int TaskEditor::selectedRelation() const {
  const int row = list_->currentRow();
  return row >= 0 && row < relations_.relationCount() ? row : -1;
}

void TaskEditor::refreshRelations() {
  {
    const QSignalBlocker block_a(part_a_);
    const QSignalBlocker block_b(part_b_);
    part_a_->setCurrentIndex(std::max(0, part_a_->findData(relations_.partA())));
    part_b_->setCurrentIndex(std::max(0, part_b_->findData(relations_.partB())));
  }
  {
    const QSignalBlocker block(step_box_);
    step_box_->clear();
    for (int i = 0; i < relations_.stepCount(); ++i) {
      const TaskStep& s = relations_.task().steps[i];
      step_box_->addItem(tr("%1 of %2: place %3 on %4")
                             .arg(i + 1)
                             .arg(relations_.stepCount())
                             .arg(QString::fromStdString(s.place), QString::fromStdString(s.on)));
    }
    step_box_->setCurrentIndex(relations_.currentStep());
    step_box_->setVisible(relations_.stepCount() > 1);
    step_label_->setVisible(relations_.stepCount() > 1);
  }
  const int row = list_->currentRow();
  {
    const QSignalBlocker block(list_);
    list_->clear();
    list_->addItems(relations_.descriptions());
    for (int i = 0; i < list_->count(); ++i) {
      QListWidgetItem* item = list_->item(i);
      item->setText(QString("%1. %2").arg(i + 1).arg(item->text()));
      const auto& conflicts = relations_.solution().conflicts;
      if (std::find(conflicts.begin(), conflicts.end(), i) != conflicts.end()) {
        item->setForeground(QColor(198, 40, 40));
        item->setToolTip(tr("In conflict: %1").arg(relations_.solution().reason));
      }
    }
    if (row >= 0 && row < list_->count()) list_->setCurrentRow(row);
  }
  actions_->setSelectedRelation(selectedRelation());
  refreshEditRow();
  refreshPicks();
  emit relationsShown();
}

void TaskEditor::refreshPicks() {
  const QString a = relations_.partA().isEmpty() ? QString("A") : relations_.partA();
  const QString b = relations_.partB().isEmpty() ? QString("B") : relations_.partB();
  const auto face = [](const std::optional<int>& f) { return f ? tr("face %1").arg(*f) : none(); };
  picks_label_->setText(
      QString("%1: %2 \u00b7 %3: %4")
          .arg(a, face(relations_.pickedFaceA()), b, face(relations_.pickedFaceB())));
  clear_picks_->setEnabled(relations_.pickedFaceA() || relations_.pickedFaceB());
}

void TaskEditor::refreshEditRow() {
  const int row = selectedRelation();
  const bool has = row >= 0;
  edit_type_->setEnabled(has);
  if (!has) {
    edit_sense_->setEnabled(false);
    edit_offset_->setEnabled(false);
    return;
  }
  const Relation& r = relations_.relations()[row];
  selectData(edit_type_, static_cast<int>(r.type));
  selectData(edit_sense_, static_cast<int>(r.sense));
  edit_sense_->setEnabled(r.type == RelationType::Parallel);
  edit_offset_->setEnabled(r.type != RelationType::Parallel);
  const QSignalBlocker block(edit_offset_);
  edit_offset_->setValue(r.offset * 1000.0);
}

}  // namespace handey
