#include "ui/widgets/workcell_tree.hpp"

#include <QFileInfo>
#include <QHeaderView>
#include <QPixmap>
#include <algorithm>
#include <cmath>

#include "core/common/pose.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

constexpr int kBodyNameRole = Qt::UserRole + 1;

QIcon swatch(const Eigen::Vector3d& rgb) {
  QPixmap pixmap(12, 12);
  pixmap.fill(QColor::fromRgbF(std::clamp(rgb.x(), 0.0, 1.0), std::clamp(rgb.y(), 0.0, 1.0),
                               std::clamp(rgb.z(), 0.0, 1.0)));
  return QIcon(pixmap);
}

QString describe(const Pose& pose) {
  const Eigen::Vector3d t = pose.translation();
  const Eigen::Vector3d rpy = rpyFromRotation(pose.linear());
  return QString("xyz (%1, %2, %3) m, rpy (%4, %5, %6) deg")
      .arg(t.x(), 0, 'f', 3)
      .arg(t.y(), 0, 'f', 3)
      .arg(t.z(), 0, 'f', 3)
      .arg(rpy.x() * 180 / M_PI, 0, 'f', 1)
      .arg(rpy.y() * 180 / M_PI, 0, 'f', 1)
      .arg(rpy.z() * 180 / M_PI, 0, 'f', 1);
}

}  // namespace

WorkcellTree::WorkcellTree(QWidget* parent) : QTreeWidget(parent) {
  setColumnCount(2);
  setHeaderLabels({tr("Name"), tr("Details")});
  header()->setSectionResizeMode(0, QHeaderView::ResizeToContents);
  setRootIsDecorated(true);
  setUniformRowHeights(true);
  setToolTip(tr("Double-click a body to frame it in the view"));
  connect(this, &QTreeWidget::itemActivated, this, [this](QTreeWidgetItem* item, int) {
    const QString name = item->data(0, kBodyNameRole).toString();
    if (!name.isEmpty()) emit bodyActivated(name);
  });
}

void WorkcellTree::showWorkcell(const WorkcellController& workcell) {
  clear();
  if (!workcell.hasScene()) return;
  const Scene& scene = workcell.scene();
  auto* parts = new QTreeWidgetItem(this, {tr("Parts")});
  auto* obstacles = new QTreeWidgetItem(this, {tr("Obstacles")});
  auto* clutter = new QTreeWidgetItem(this, {tr("Clutter"), tr("seen, not modelled")});
  clutter->setToolTip(0, tr("Present in the world (the range finder sees it) but unknown to "
                            "the planner; drawn hatched and translucent"));
  for (const Body& body : scene.bodies()) {
    QTreeWidgetItem* group = body.role == BodyRole::Part      ? parts
                             : body.role == BodyRole::Clutter ? clutter
                                                              : obstacles;
    const QString shape = body.shape.kind == handey::Shape::Kind::Box
                              ? QString("box %1×%2×%3")
                                    .arg(body.shape.box.x(), 0, 'g', 3)
                                    .arg(body.shape.box.y(), 0, 'g', 3)
                                    .arg(body.shape.box.z(), 0, 'g', 3)
                              : QFileInfo(QString::fromStdString(body.shape.mesh)).fileName();
    const int faces = body.geometry ? static_cast<int>(body.geometry->faces().size()) : 0;
    auto* item = new QTreeWidgetItem(
        group, {QString::fromStdString(body.name), tr("%1 · %2 faces").arg(shape).arg(faces)});
    item->setData(0, kBodyNameRole, QString::fromStdString(body.name));
    item->setIcon(0, swatch(body.color.value_or(Eigen::Vector3d(0.6, 0.6, 0.6))));
    const QString tip = QString("%1 (%2)\n%3\n%4")
                            .arg(QString::fromStdString(body.name), toString(body.role),
                                 body.shape.kind == handey::Shape::Kind::Box
                                     ? shape
                                     : QString::fromStdString(body.shape.mesh_resolved),
                                 describe(body.pose));
    item->setToolTip(0, tip);
    item->setToolTip(1, tip);
  }
  if (ArmModelPtr arm = workcell.arm()) {
    auto* robot =
        new QTreeWidgetItem(this, {tr("Robot"), tr("%1 · %2 joints · tool %3")
                                                    .arg(QString::fromStdString(arm->name()))
                                                    .arg(arm->dof())
                                                    .arg(QString::fromStdString(arm->toolLink()))});
    const Eigen::VectorXd& q = workcell.configuration();
    for (int i = 0; i < arm->dof() && i < q.size(); ++i) {
      const Joint& joint = arm->joints()[static_cast<std::size_t>(i)];
      new QTreeWidgetItem(robot, {QString::fromStdString(joint.name),
                                  tr("%1 deg  [%2, %3]")
                                      .arg(q[i] * 180 / M_PI, 0, 'f', 1)
                                      .arg(joint.lower * 180 / M_PI, 0, 'f', 0)
                                      .arg(joint.upper * 180 / M_PI, 0, 'f', 0)});
    }
  }
  const RangeFinderSpec& rf = scene.range_finder;
  auto* sensor = new QTreeWidgetItem(this, {tr("Range finder"), tr("%1 x %2 px · range %3-%4 m")
                                                                    .arg(rf.width)
                                                                    .arg(rf.height)
                                                                    .arg(rf.min_range)
                                                                    .arg(rf.max_range)});
  sensor->setToolTip(1, describe(rf.pose));
  for (QTreeWidgetItem* group : {parts, obstacles, clutter}) {
    if (group->childCount() == 0) {
      delete group;
    } else {
      group->setText(0, QString("%1 (%2)").arg(group->text(0)).arg(group->childCount()));
      group->setExpanded(true);
    }
  }
}

}  // namespace handey
