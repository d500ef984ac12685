#pragma once
// The workcell's contents as a tree (parts, obstacles, clutter the planner does not know,
// robot, range finder); activating a body asks the view to frame it.

#include <QTreeWidget>

namespace handey {

class WorkcellController;

class WorkcellTree : public QTreeWidget {
  Q_OBJECT

 public:
  explicit WorkcellTree(QWidget* parent = nullptr);

 public slots:
  void showWorkcell(const handey::WorkcellController& workcell);

 signals:
  /// A body was double-clicked or chosen with Enter.
  void bodyActivated(const QString& name);
};

}  // namespace handey
