#include "ui/widgets/task_panel.hpp"

#include <QFrame>
#include <QScrollArea>
#include <QSplitter>
#include <QVBoxLayout>

#include "ui/widgets/relation_actions.hpp"

namespace handey {

TaskPanel::TaskPanel(WorkcellController& workcell, RelationController& relations,
                     PlanController& plans, QWidget* parent)
    : QWidget(parent) {
  actions_ = new RelationActions(relations, this);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(4, 4, 4, 4);
  auto* splitter = new QSplitter(Qt::Vertical, this);
  splitter->setObjectName("TaskPanelSplitter");
  splitter->setChildrenCollapsible(false);
  editor_ = new TaskEditor(workcell, relations, *actions_, this);
  plan_panel_ = new PlanPanel(workcell, relations, plans, this);
  // The Plan button depends on the relations there are.
  connect(editor_, &TaskEditor::relationsShown, plan_panel_, &PlanPanel::refreshButtons);
  // Each half scrolls rather than making the dock (and the window) taller than the screen.
  for (QWidget* section : {static_cast<QWidget*>(editor_), static_cast<QWidget*>(plan_panel_)}) {
    auto* scroll = new QScrollArea(splitter);
    scroll->setWidget(section);
    scroll->setWidgetResizable(true);
    scroll->setFrameShape(QFrame::NoFrame);
    splitter->addWidget(scroll);
  }
  splitter->setStretchFactor(0, 4);
  splitter->setStretchFactor(1, 5);
  layout->addWidget(splitter);
}

}  // namespace handey
