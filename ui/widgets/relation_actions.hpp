#pragma once
// The relation commands as QActions, shared by the toolbar, the Relation and Edit menus, the
// task panel and the 3-D view's context menu: Against, Parallel, Coplanar between the picked
// faces (enabled only with both picks), clear the picks, delete, undo and redo.

#include <QObject>

#include "core/relations/relation.hpp"

class QAction;
class QMenu;
class QWidget;

namespace handey {

class RelationController;

class RelationActions : public QObject {
  Q_OBJECT

 public:
  RelationActions(RelationController& relations, QObject* parent = nullptr);

  QAction* against() const { return against_; }
  QAction* parallel() const { return parallel_; }
  QAction* coplanar() const { return coplanar_; }
  QAction* clearPicks() const { return clear_picks_; }
  /// Deletes the relation selectedRelation() names.
  QAction* remove() const { return remove_; }
  QAction* undo() const { return undo_; }
  QAction* redo() const { return redo_; }

  /// The sense a new Parallel relation gets, the offset (m) a new Against or Coplanar one gets.
  Sense defaultSense() const { return default_sense_; }
  double defaultOffset() const { return default_offset_; }
  /// The relation Delete acts on (-1: none).
  int selectedRelation() const { return selected_; }

  /// Against, Parallel and Coplanar, then Clear picks, for a menu or a context menu.
  void addRelationActions(QWidget* menu_or_toolbar) const;

 public slots:
  void setDefaultSense(handey::Sense sense) { default_sense_ = sense; }
  void setDefaultOffset(double offset_m) { default_offset_ = offset_m; }
  void setSelectedRelation(int index);
  /// Enabled states and texts from the controller (picks, history, relations).
  void refresh();

 private:
  QAction* make(const QString& text, const QKeySequence& key, const QString& tip);

  RelationController& relations_;
  QAction* against_ = nullptr;
  QAction* parallel_ = nullptr;
  QAction* coplanar_ = nullptr;
  QAction* clear_picks_ = nullptr;
  QAction* remove_ = nullptr;
  QAction* undo_ = nullptr;
  QAction* redo_ = nullptr;
  Sense default_sense_ = Sense::Either;
  double default_offset_ = 0.0;
  int selected_ = -1;
};

/// "Against (A)": a control's tooltip with its shortcut, as the toolbars and panels show it.
QString withShortcut(const QString& tip, const QKeySequence& key);

}  // namespace handey
