#include "ui/widgets/main_window.hpp"

#include <QAction>
#include <QApplication>
#include <QCloseEvent>
#include <QComboBox>
#include <QDir>
#include <QDockWidget>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QLabel>
#include <QMenu>
#include <QMenuBar>
#include <QMessageBox>
#include <QPixmap>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QSaveFile>
#include <QSettings>
#include <QStatusBar>
#include <QStyle>
#include <QToolBar>
#include <QVBoxLayout>

#include "ui/controllers/message_log.hpp"
#include "ui/controllers/perception_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/recent_files.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/resource_paths.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/depth_view.hpp"
#include "ui/widgets/icons.hpp"
#include "ui/widgets/task_panel.hpp"
#include "ui/widgets/workcell_tree.hpp"
#include "ui/widgets/workcell_view.hpp"

namespace handey {
namespace {
constexpr const char* kGeometryKey = "main_window/geometry";
constexpr const char* kStateKey = "main_window/state";
}  // namespace

MainWindow::MainWindow(WorkcellController& workcell, MessageLog& log, Options options,
                       QWidget* parent)
    : QMainWindow(parent), workcell_(workcell), log_(log), options_(options) {
  setWindowTitle(tr("Handey"));
  setObjectName("MainWindow");
  view_ = new WorkcellView(this);
  view_->setObjectName("WorkcellView");
  setCentralWidget(view_);
  recent_ = new RecentFiles("recent/scenes", 8, this);
  perception_ = new PerceptionController(this);
  log_.follow(perception_);
  relations_ = new RelationController(this);
  plans_ = new PlanController(this);
  log_.follow(relations_);
  log_.follow(plans_);

  createDocks();
  createTaskDock();
  createPerceptionDock();
  createActions();

  status_label_ = new QLabel(this);
  status_label_->setObjectName("StatusArea");
  statusBar()->addWidget(status_label_, 1);
  scene_label_ = new QLabel(this);
  statusBar()->addPermanentWidget(scene_label_);
  for (const LogEntry& entry : log_.entries()) appendLog(entry);

  connect(&workcell_, &WorkcellController::sceneLoaded, this, &MainWindow::showWorkcell);
  connect(&workcell_, &WorkcellController::configurationChanged, this, [this] {
    view_->updateArm(workcell_);
    tree_->showWorkcell(workcell_);
  });
  connect(&log_, &MessageLog::entryAdded, this, &MainWindow::appendLog);
  connect(&log_, &MessageLog::cleared, log_text_, &QPlainTextEdit::clear);
  connect(recent_, &RecentFiles::changed, this, &MainWindow::rebuildRecentMenu);
  rebuildRecentMenu();

  resize(1280, 800);
  if (options_.persist_settings) {
    QSettings settings;
    restoreGeometry(settings.value(kGeometryKey).toByteArray());
    restoreState(settings.value(kStateKey).toByteArray());
  }
  if (log_.entries().isEmpty()) log_.info(tr("Ready"));
}

MainWindow::~MainWindow() = default;

void MainWindow::createDocks() {
  auto* dock = new QDockWidget(tr("Log"), this);
  dock->setObjectName("LogDock");
  log_text_ = new QPlainTextEdit(dock);
  log_text_->setReadOnly(true);
  log_text_->setMaximumBlockCount(5000);
  log_text_->setToolTip(tr("Every status and error message of this session"));
  dock->setWidget(log_text_);
  addDockWidget(Qt::BottomDockWidgetArea, dock);
  resizeDocks({dock}, {110}, Qt::Vertical);

  auto* contents = new QDockWidget(tr("Workcell"), this);
  contents->setObjectName("WorkcellDock");
  tree_ = new WorkcellTree(contents);
  contents->setWidget(tree_);
  addDockWidget(Qt::LeftDockWidgetArea, contents);
  resizeDocks({contents}, {330}, Qt::Horizontal);
  connect(tree_, &WorkcellTree::bodyActivated, view_, &WorkcellView::focusOnBody);
}

void MainWindow::createPerceptionDock() {
  auto* dock = new QDockWidget(tr("Perception"), this);
  dock->setObjectName("PerceptionDock");
  auto* panel = new QWidget(dock);
  auto* layout = new QVBoxLayout(panel);
  depth_view_ = new DepthView(*perception_, panel);
  depth_view_->setObjectName("DepthView");
  layout->addWidget(depth_view_, 1);
  auto* row = new QHBoxLayout;
  auto* acquire = new QPushButton(tr("Acquire"), panel);
  acquire->setToolTip(tr("Take a depth map with the scene's range finder (simulated)"));
  part_box_ = new QComboBox(panel);
  part_box_->setToolTip(tr("The part to find"));
  auto* locate = new QPushButton(tr("Locate"), panel);
  locate->setToolTip(tr("Find the part in the depth map: matched edges green, the others magenta"));
  row->addWidget(acquire);
  row->addWidget(part_box_, 1);
  row->addWidget(locate);
  layout->addLayout(row);
  perception_status_ = new QLabel(tr("No depth map"), panel);
  perception_status_->setObjectName("PerceptionStatus");
  layout->addWidget(perception_status_);
  dock->setWidget(panel);
  addDockWidget(Qt::RightDockWidgetArea, dock);
  // One column on the right: the task dock and this one as tabs.
  if (auto* task = findChild<QDockWidget*>("TaskDock")) {
    tabifyDockWidget(task, dock);
    task->raise();
  }
  resizeDocks({dock}, {340}, Qt::Horizontal);
  connect(acquire, &QPushButton::clicked, this, [this] {
    if (workcell_.hasScene() && perception_->acquire(workcell_.scene())) {
      perception_status_->setText(tr("Depth map %1 x %2, %3 to %4 m")
                                      .arg(perception_->map().width())
                                      .arg(perception_->map().height())
                                      .arg(perception_->minDepth(), 0, 'f', 2)
                                      .arg(perception_->maxDepth(), 0, 'f', 2));
    }
  });
  connect(locate, &QPushButton::clicked, this, [this] {
    if (workcell_.hasScene()) perception_->locate(workcell_.scene(), part_box_->currentText());
  });
  connect(
      perception_, &PerceptionController::locateFinished, this, [this](bool found, double score) {
        perception_status_->setText(found ? tr("Found, score %1; %2 alternative pose(s)")
                                                .arg(score, 0, 'f', 2)
                                                .arg(perception_->alternatives().size())
                                          : tr("Not found: %1").arg(perception_->notFoundReason()));
      });
  connect(depth_view_, &DepthView::cursorTextChanged, this, [this](const QString& text) {
    if (!text.isEmpty()) statusBar()->showMessage(text, 3000);
  });
}

void MainWindow::createTaskDock() {
  auto* dock = new QDockWidget(tr("Task and plan"), this);
  dock->setObjectName("TaskDock");
  task_panel_ = new TaskPanel(workcell_, *relations_, *plans_, dock);
  task_panel_->setObjectName("TaskPanel");
  dock->setWidget(task_panel_);
  addDockWidget(Qt::RightDockWidgetArea, dock);
}

void MainWindow::createActions() {
  QMenu* file = menuBar()->addMenu(tr("&File"));
  QAction* open = file->addAction(style()->standardIcon(QStyle::SP_DialogOpenButton),
                                  tr("&Open scene..."), this, &MainWindow::openSceneDialog);
  open->setShortcut(QKeySequence::Open);
  open->setToolTip(tr("Open a workcell scene file (*.scene.json)"));
  recent_menu_ = file->addMenu(tr("Open &recent"));
  file->addSeparator();
  QAction* quit = file->addAction(tr("&Quit"), this, &QWidget::close);
  quit->setShortcut(QKeySequence::Quit);

  QMenu* view = menuBar()->addMenu(tr("&View"));
  QToolBar* toolbar = addToolBar(tr("View"));
  toolbar->setObjectName("ViewToolBar");
  toolbar->setToolButtonStyle(Qt::ToolButtonTextBesideIcon);
  toolbar->setIconSize(QSize(22, 22));
  toolbar->addAction(open);
  toolbar->addSeparator();
  struct ViewAction {
    QString text;
    QString key;
    StandardView view;
    QString tip;
  };
  QAction* fit = view->addAction(fitViewIcon(), tr("&Fit view"), view_, &WorkcellView::fitView);
  fit->setShortcut(QKeySequence("F"));
  fit->setToolTip(tr("Fit the whole workcell in the view (F)"));
  toolbar->addAction(fit);
  QAction* v_area = view->addAction(viewIcon(StandardView::VArea), tr("Zoom to &V-area"), view_,
                                    &WorkcellView::zoomToVArea);
  v_area->setShortcut(QKeySequence("V"));
  v_area->setToolTip(tr("Frame the V-area, the range finder's field on the table (V)"));
  toolbar->addAction(v_area);
  view->addSeparator();
  const ViewAction views[] = {
      {tr("&Home view"), "H", StandardView::Home, tr("Front-side view of the table")},
      {tr("F&ront"), "1", StandardView::Front, tr("Look along +y")},
      {tr("&Back"), "Ctrl+1", StandardView::Back, tr("Look along -y")},
      {tr("&Right side"), "3", StandardView::Right, tr("Look along -x")},
      {tr("&Left side"), "Ctrl+3", StandardView::Left, tr("Look along +x")},
      {tr("&Top"), "7", StandardView::Top, tr("Look down")},
      {tr("&Iso"), "9", StandardView::Iso, tr("Isometric view")},
  };
  for (const ViewAction& v : views) {
    const StandardView which = v.view;
    QAction* action = view->addAction(viewIcon(which), v.text, this,
                                      [this, which] { view_->setStandardView(which); });
    action->setShortcut(QKeySequence(v.key));
    action->setToolTip(QString("%1 (%2)").arg(v.tip, v.key));
    if (which != StandardView::Back && which != StandardView::Left) toolbar->addAction(action);
  }
  view->addSeparator();
  for (QDockWidget* dock : findChildren<QDockWidget*>()) view->addAction(dock->toggleViewAction());
  view->addAction(toolbar->toggleViewAction());

  QMenu* help = menuBar()->addMenu(tr("&Help"));
  help->addAction(tr("&About Handey"), this, [this] {
    QMessageBox::about(this, tr("About Handey"),
                       tr("<b>Handey</b> — a task-level robot programming workstation.<br>"
                          "State what the assembly should look like; Handey plans how."));
  });
}

void MainWindow::rebuildRecentMenu() {
  recent_menu_->clear();
  const QStringList files = recent_->files();
  for (const QString& file : files) {
    recent_menu_->addAction(QFileInfo(file).fileName(), this, [this, file] { openScene(file); })
        ->setToolTip(file);
  }
  if (files.isEmpty()) recent_menu_->addAction(tr("(none)"))->setEnabled(false);
  recent_menu_->addSeparator();
  recent_menu_->addAction(tr("Clear list"), recent_, &RecentFiles::clear)
      ->setEnabled(!files.isEmpty());
}

void MainWindow::openSceneDialog() {
  const QString start = workcell_.scenePath().isEmpty()
                            ? QDir(modelsDir()).absoluteFilePath("scenes")
                            : QFileInfo(workcell_.scenePath()).absolutePath();
  const QString path = QFileDialog::getOpenFileName(
      this, tr("Open scene"), start, tr("Handey scenes (*.scene.json);;JSON files (*.json)"));
  if (!path.isEmpty()) openScene(path);
}

void MainWindow::openScene(const QString& path) { workcell_.loadScene(path); }

void MainWindow::showWorkcell() {
  view_->showWorkcell(workcell_);
  tree_->showWorkcell(workcell_);
  const Scene& scene = workcell_.scene();
  setWindowTitle(QString("Handey — %1").arg(QFileInfo(workcell_.scenePath()).fileName()));
  int parts = 0, clutter = 0;
  for (const Body& body : scene.bodies()) {
    parts += body.role == BodyRole::Part;
    clutter += body.role == BodyRole::Clutter;
  }
  scene_label_->setText(
      tr("%1 · %2 bodies (%3 parts, %4 clutter) · %5")
          .arg(QString::fromStdString(scene.name))
          .arg(scene.bodies().size())
          .arg(parts)
          .arg(clutter)
          .arg(workcell_.arm() ? QString::fromStdString(workcell_.arm()->name()) : tr("no robot")));
  relations_->setScene(scene);
  plans_->setWorld(scene);
  part_box_->clear();
  for (const Body& body : scene.bodies()) {
    if (body.role == BodyRole::Part) part_box_->addItem(QString::fromStdString(body.name));
  }
  if (options_.persist_settings) recent_->add(workcell_.scenePath());
}

void MainWindow::appendLog(const LogEntry& entry) {
  // The status area shows the latest message; errors stand out in red until the next one.
  status_label_->setText(entry.text);
  status_label_->setToolTip(entry.text);
  status_label_->setStyleSheet(
      entry.level == LogEntry::Level::Error ? "color: #c62828; font-weight: bold;" : "");
  const QString line = MessageLog::format(entry).toHtmlEscaped();
  switch (entry.level) {
    case LogEntry::Level::Error:
      log_text_->appendHtml(QString("<span style='color:#c62828'>%1</span>").arg(line));
      break;
    case LogEntry::Level::Warning:
      log_text_->appendHtml(QString("<span style='color:#b26a00'>%1</span>").arg(line));
      break;
    case LogEntry::Level::Info:
      log_text_->appendHtml(line);
      break;
  }
}

bool MainWindow::saveScreenshot(const QString& path) {
  view_->refresh();
  const QPixmap pixmap = grab();
  QSaveFile file(path);
  if (pixmap.isNull() || !file.open(QIODevice::WriteOnly) || !pixmap.save(&file, "PNG") ||
      !file.commit()) {
    log_.error(tr("Cannot write the screenshot %1: %2").arg(path, file.errorString()));
    return false;
  }
  log_.info(tr("Screenshot written to %1").arg(path));
  return true;
}

void MainWindow::closeEvent(QCloseEvent* event) {
  if (options_.persist_settings) {
    QSettings settings;
    settings.setValue(kGeometryKey, saveGeometry());
    settings.setValue(kStateKey, saveState());
  }
  event->accept();
}

}  // namespace handey
