#include "ui/widgets/teleop_panel.hpp"

#include <QComboBox>
#include <QFocusEvent>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QKeyEvent>
#include <QLabel>
#include <QPushButton>
#include <QSlider>
#include <QVBoxLayout>

#include "ui/controllers/teleop_controller.hpp"

namespace handey {
namespace {

constexpr const char* kAxes[] = {"x", "y", "z"};

// Key -> (axis, direction) of a Cartesian jog; Shift turns a translation into a rotation.
bool keyAxis(int key, int& axis, int& direction) {
  switch (key) {
    case Qt::Key_Right:
      axis = 0;
      direction = 1;
      return true;
    case Qt::Key_Left:
      axis = 0;
      direction = -1;
      return true;
    case Qt::Key_Up:
      axis = 1;
      direction = 1;
      return true;
    case Qt::Key_Down:
      axis = 1;
      direction = -1;
      return true;
    case Qt::Key_PageUp:
      axis = 2;
      direction = 1;
      return true;
    case Qt::Key_PageDown:
      axis = 2;
      direction = -1;
      return true;
    default:
      return false;
  }
}

}  // namespace

TeleopPanel::TeleopPanel(TeleopController& teleop, QWidget* parent)
    : QWidget(parent), teleop_(teleop) {
  setFocusPolicy(Qt::StrongFocus);
  const QString keys =
      tr("Keys (click the panel first): Left/Right = -x/+x, Down/Up = -y/+y, PgDn/PgUp = -z/+z; "
         "with Shift the same keys rotate about x, y, z; O opens, C closes the gripper. Hold a "
         "key or a button to jog, release to stop.");
  setToolTip(keys);
  auto* layout = new QVBoxLayout(this);

  joints_box_ = new QGroupBox(tr("Joints"), this);
  joints_box_->setToolTip(
      tr("Hold - or + to turn a joint; it slows near its limit and stops "
         "there or before contact"));
  new QGridLayout(joints_box_);
  layout->addWidget(joints_box_);

  auto* cart = new QGroupBox(tr("Tool (Cartesian)"), this);
  cart->setToolTip(keys);
  auto* grid = new QGridLayout(cart);
  for (int rotate = 0; rotate < 2; ++rotate) {
    for (int axis = 0; axis < 3; ++axis) {
      for (int d = 0; d < 2; ++d) {
        const int direction = d == 0 ? -1 : 1;
        const QString name = QString("%1%2%3")
                                 .arg(rotate ? "r" : "")
                                 .arg(direction < 0 ? "-" : "+")
                                 .arg(kAxes[axis]);
        const QString key = rotate ? tr("Shift+") : QString();
        const QString keyname = axis == 0   ? (direction > 0 ? tr("Right") : tr("Left"))
                                : axis == 1 ? (direction > 0 ? tr("Up") : tr("Down"))
                                            : (direction > 0 ? tr("PgUp") : tr("PgDn"));
        QPushButton* b =
            makeHoldButton(name, (rotate ? tr("Rotate the tool about %1 %2 (hold; key %3%4)")
                                         : tr("Move the tool along %1 %2 (hold; key %3%4)"))
                                     .arg(direction < 0 ? "-" : "+")
                                     .arg(kAxes[axis])
                                     .arg(key, keyname));
        b->setObjectName(QString("Jog_%1%2%3")
                             .arg(rotate ? "r" : "t")
                             .arg(kAxes[axis])
                             .arg(direction < 0 ? "minus" : "plus"));
        connect(b, &QPushButton::pressed, this, [this, rotate, axis, direction] {
          teleop_.startCartesianJog(rotate != 0, axis, direction);
        });
        cartesian_[rotate][axis][d] = b;
        grid->addWidget(b, rotate, axis * 2 + d);
      }
    }
  }
  auto* settings = new QHBoxLayout();
  frame_ = new QComboBox(cart);
  frame_->setObjectName("JogFrame");
  frame_->addItem(tr("tool frame"), static_cast<int>(JogFrame::Tool));
  frame_->addItem(tr("world frame"), static_cast<int>(JogFrame::World));
  frame_->setToolTip(tr("The frame the Cartesian directions are in"));
  connect(frame_, QOverload<int>::of(&QComboBox::currentIndexChanged), this,
          [this](int i) { teleop_.setFrame(i == 0 ? JogFrame::Tool : JogFrame::World); });
  settings->addWidget(frame_);
  settings->addWidget(new QLabel(tr("Speed"), cart));
  speed_ = new QSlider(Qt::Horizontal, cart);
  speed_->setObjectName("JogSpeed");
  speed_->setRange(5, 100);
  speed_->setValue(static_cast<int>(teleop_.speed() * 100.0 + 0.5));
  speed_->setToolTip(tr("Share of full speed (joints: their velocity limit; tool: %1 m/s, "
                        "%2 rad/s)")
                         .arg(TeleopController::kMaxLinear)
                         .arg(TeleopController::kMaxAngular));
  connect(speed_, &QSlider::valueChanged, this, [this](int v) { teleop_.setSpeed(v / 100.0); });
  settings->addWidget(speed_, 1);
  grid->addLayout(settings, 2, 0, 1, 6);
  layout->addWidget(cart);

  auto* gripper = new QHBoxLayout();
  open_ = new QPushButton(tr("Open"), this);
  open_->setObjectName("GripperOpen");
  open_->setToolTip(tr("Open the gripper fully: a held part is released where it is (key O)"));
  close_ = new QPushButton(tr("Close"), this);
  close_->setObjectName("GripperClose");
  close_->setToolTip(
      tr("Close the gripper: a part between the fingers is gripped and follows (key C)"));
  connect(open_, &QPushButton::clicked, &teleop_, &TeleopController::openGripper);
  connect(close_, &QPushButton::clicked, &teleop_, &TeleopController::closeGripper);
  gripper->addWidget(new QLabel(tr("Gripper"), this));
  gripper->addWidget(open_);
  gripper->addWidget(close_);
  layout->addLayout(gripper);

  status_ = new QLabel(teleop_.statusText(), this);
  status_->setObjectName("JogStatus");
  status_->setWordWrap(true);
  status_->setToolTip(
      tr("The last step: moved, slowed (and why) or stopped (and why), and the "
         "clearance to the nearest modelled body"));
  layout->addWidget(status_);

  connect(&teleop_, &TeleopController::jogged, this, &TeleopPanel::showResult);
  connect(&teleop_, &TeleopController::sceneChanged, this, &TeleopPanel::rebuildJoints);
  rebuildJoints();
}

QPushButton* TeleopPanel::makeHoldButton(const QString& text, const QString& tip) {
  auto* b = new QPushButton(text, this);
  b->setToolTip(tip);
  b->setFocusPolicy(Qt::NoFocus);  // keys stay with the panel
  connect(b, &QPushButton::released, &teleop_, &TeleopController::stopJog);
  return b;
}

void TeleopPanel::rebuildJoints() {
  auto* grid = static_cast<QGridLayout*>(joints_box_->layout());
  while (QLayoutItem* item = grid->takeAt(0)) {
    delete item->widget();
    delete item;
  }
  joint_rows_.clear();
  const QStringList names = teleop_.jointNames();
  for (int j = 0; j < names.size(); ++j) {
    auto* label = new QLabel(QString("%1  %2").arg(j + 1).arg(names[j]), joints_box_);
    JointRow row;
    row.minus =
        makeHoldButton("-", tr("Turn joint %1 (%2) negative (hold)").arg(j + 1).arg(names[j]));
    row.plus =
        makeHoldButton("+", tr("Turn joint %1 (%2) positive (hold)").arg(j + 1).arg(names[j]));
    row.minus->setParent(joints_box_);
    row.plus->setParent(joints_box_);
    row.minus->setObjectName(QString("Jog_j%1minus").arg(j + 1));
    row.plus->setObjectName(QString("Jog_j%1plus").arg(j + 1));
    connect(row.minus, &QPushButton::pressed, this, [this, j] { teleop_.startJointJog(j, -1); });
    connect(row.plus, &QPushButton::pressed, this, [this, j] { teleop_.startJointJog(j, 1); });
    grid->addWidget(label, j, 0);
    grid->addWidget(row.minus, j, 1);
    grid->addWidget(row.plus, j, 2);
    joint_rows_.push_back(row);
  }
  const bool enabled = teleop_.hasScene();
  for (auto& r : cartesian_)
    for (auto& a : r)
      for (QPushButton* b : a) b->setEnabled(enabled);
  open_->setEnabled(enabled);
  close_->setEnabled(enabled);
  status_->setText(teleop_.statusText());
}

QPushButton* TeleopPanel::jointButton(int joint, int direction) const {
  if (joint < 0 || joint >= static_cast<int>(joint_rows_.size())) return nullptr;
  return direction < 0 ? joint_rows_[static_cast<std::size_t>(joint)].minus
                       : joint_rows_[static_cast<std::size_t>(joint)].plus;
}

QPushButton* TeleopPanel::cartesianButton(bool rotate, int axis, int direction) const {
  if (axis < 0 || axis > 2) return nullptr;
  return cartesian_[rotate ? 1 : 0][axis][direction < 0 ? 0 : 1];
}

void TeleopPanel::showResult(const JogResult& result) {
  status_->setText(teleop_.statusText());
  const char* colour = result.status == JogResult::Status::Stopped  ? "#b00020"
                       : result.status == JogResult::Status::Slowed ? "#b36b00"
                                                                    : "#1b5e20";
  status_->setStyleSheet(QString("color: %1;").arg(colour));
  status_->setProperty("status", toString(result.status));
}

void TeleopPanel::keyPressEvent(QKeyEvent* event) {
  int axis = 0, direction = 0;
  if (event->isAutoRepeat()) {
    event->accept();
    return;
  }
  if (keyAxis(event->key(), axis, direction)) {
    held_key_ = event->key();
    teleop_.startCartesianJog((event->modifiers() & Qt::ShiftModifier) != 0, axis, direction);
    event->accept();
    return;
  }
  if (event->key() == Qt::Key_O) {
    teleop_.openGripper();
  } else if (event->key() == Qt::Key_C) {
    teleop_.closeGripper();
  } else {
    QWidget::keyPressEvent(event);
    return;
  }
  event->accept();
}

void TeleopPanel::keyReleaseEvent(QKeyEvent* event) {
  if (event->isAutoRepeat()) {
    event->accept();
    return;
  }
  if (event->key() == held_key_) {
    held_key_ = 0;
    teleop_.stopJog();
    event->accept();
    return;
  }
  QWidget::keyReleaseEvent(event);
}

void TeleopPanel::focusOutEvent(QFocusEvent* event) {
  // A key released while another window has the focus never arrives here: stop on leaving.
  if (held_key_ != 0) {
    held_key_ = 0;
    teleop_.stopJog();
  }
  QWidget::focusOutEvent(event);
}

}  // namespace handey
