#include "ui/widgets/relation_actions.hpp"

#include <QAction>
#include <QApplication>
#include <QKeySequence>
#include <QStyle>
#include <QWidget>

#include "ui/controllers/relation_controller.hpp"

namespace handey {

QString withShortcut(const QString& tip, const QKeySequence& key) {
  if (key.isEmpty()) return tip;
  return QString("%1 (%2)").arg(tip, key.toString(QKeySequence::NativeText));
}

RelationActions::RelationActions(RelationController& relations, QObject* parent)
    : QObject(parent), relations_(relations) {
  against_ = make(tr("&Against"), QKeySequence("A"),
                  tr("Add a relation: the picked face of A lies against the picked face of B, "
                     "facing it (at the default offset)"));
  parallel_ = make(tr("&Parallel"), QKeySequence("P"),
                   tr("Add a relation: the picked face of A is parallel to the picked face of B "
                      "(in the default sense)"));
  coplanar_ = make(tr("&Coplanar"), QKeySequence("C"),
                   tr("Add a relation: the picked face of A lies in the plane of the picked face "
                      "of B, facing the same way (at the default offset)"));
  clear_picks_ = make(tr("C&lear picks"), QKeySequence(Qt::Key_Escape),
                      tr("Forget the picked faces of A and B"));
  remove_ = make(tr("&Delete relation"), QKeySequence::Delete,
                 tr("Delete the relation selected in the task panel"));
  undo_ = make(tr("&Undo"), QKeySequence::Undo, tr("Undo the last change of the relations"));
  redo_ = make(tr("&Redo"), QKeySequence::Redo, tr("Redo the change last undone"));
  undo_->setIcon(QApplication::style()->standardIcon(QStyle::SP_ArrowBack));
  redo_->setIcon(QApplication::style()->standardIcon(QStyle::SP_ArrowForward));

  connect(against_, &QAction::triggered, this, [this] {
    relations_.addRelation(RelationType::Against, Sense::Either, default_offset_);
  });
  connect(parallel_, &QAction::triggered, this,
          [this] { relations_.addRelation(RelationType::Parallel, default_sense_); });
  connect(coplanar_, &QAction::triggered, this, [this] {
    relations_.addRelation(RelationType::Coplanar, Sense::Either, default_offset_);
  });
  connect(clear_picks_, &QAction::triggered, &relations_, &RelationController::clearPicks);
  connect(remove_, &QAction::triggered, this, [this] {
    if (selected_ >= 0) relations_.removeRelation(selected_);
  });
  connect(undo_, &QAction::triggered, &relations_, &RelationController::undo);
  connect(redo_, &QAction::triggered, &relations_, &RelationController::redo);

  connect(&relations_, &RelationController::pickChanged, this, &RelationActions::refresh);
  connect(&relations_, &RelationController::historyChanged, this, &RelationActions::refresh);
  connect(&relations_, &RelationController::relationsChanged, this, [this] {
    if (selected_ >= relations_.relationCount()) selected_ = -1;
    refresh();
  });
  refresh();
}

QAction* RelationActions::make(const QString& text, const QKeySequence& key, const QString& tip) {
  auto* action = new QAction(text, this);
  action->setShortcut(key);
  action->setToolTip(withShortcut(tip, key));
  action->setStatusTip(tip);
  action->setProperty("tip", tip);
  return action;
}

void RelationActions::addRelationActions(QWidget* widget) const {
  widget->addAction(against_);
  widget->addAction(parallel_);
  widget->addAction(coplanar_);
  widget->addAction(clear_picks_);
}

void RelationActions::setSelectedRelation(int index) {
  selected_ = index >= 0 && index < relations_.relationCount() ? index : -1;
  refresh();
}

void RelationActions::refresh() {
  const bool both = relations_.pickedFaceA() && relations_.pickedFaceB();
  for (QAction* a : {against_, parallel_, coplanar_}) a->setEnabled(both);
  clear_picks_->setEnabled(relations_.pickedFaceA() || relations_.pickedFaceB());
  remove_->setEnabled(selected_ >= 0 && selected_ < relations_.relationCount());
  undo_->setEnabled(relations_.canUndo());
  redo_->setEnabled(relations_.canRedo());
  undo_->setText(relations_.canUndo() ? tr("&Undo %1").arg(relations_.undoText()) : tr("&Undo"));
  redo_->setText(relations_.canRedo() ? tr("&Redo %1").arg(relations_.redoText()) : tr("&Redo"));
  // Toolbar buttons show the icon text: short, whatever the menu says.
  undo_->setIconText(tr("Undo"));
  redo_->setIconText(tr("Redo"));
  const QString why = both ? QString() : tr(" — pick a face of A and a face of B first");
  for (QAction* a : {against_, parallel_, coplanar_}) {
    a->setToolTip(withShortcut(a->property("tip").toString(), a->shortcut()) + why);
  }
  undo_->setToolTip(withShortcut(
      relations_.canUndo() ? tr("Undo: %1").arg(relations_.undoText()) : tr("Nothing to undo"),
      undo_->shortcut()));
  redo_->setToolTip(withShortcut(
      relations_.canRedo() ? tr("Redo: %1").arg(relations_.redoText()) : tr("Nothing to redo"),
      redo_->shortcut()));
}

}  // namespace handey
