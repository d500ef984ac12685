#pragma once
// The teleoperation controls bound to a TeleopController: joint and Cartesian jog buttons
// (press and hold), the frame, the speed, the gripper, keys, and a status line saying whether
// the last step moved, slowed or stopped, why, and the clearance.

#include <QWidget>
#include <vector>

class QComboBox;
class QLabel;
class QPushButton;
class QSlider;

namespace handey {

class TeleopController;
struct JogResult;

class TeleopPanel : public QWidget {
  Q_OBJECT

 public:
  explicit TeleopPanel(TeleopController& teleop, QWidget* parent = nullptr);

  /// Jog buttons: joint j (0-based) in direction +1 / -1.
  QPushButton* jointButton(int joint, int direction) const;
  /// Cartesian buttons: axis 0..2 (x, y, z), translation or rotation, direction +1 / -1.
  QPushButton* cartesianButton(bool rotate, int axis, int direction) const;
  QPushButton& openButton() const { return *open_; }
  QPushButton& closeButton() const { return *close_; }
  QSlider& speedSlider() const { return *speed_; }
  QComboBox& frameBox() const { return *frame_; }
  QLabel& statusLine() const { return *status_; }

 public slots:
  /// Rebuilds the joint buttons for the controller's arm.
  void rebuildJoints();
  void showResult(const handey::JogResult& result);

 protected:
  void keyPressEvent(QKeyEvent* event) override;
  void keyReleaseEvent(QKeyEvent* event) override;
  void focusOutEvent(QFocusEvent* event) override;

 private:
  struct JointRow {
    QPushButton* minus = nullptr;
    QPushButton* plus = nullptr;
  };
  QPushButton* makeHoldButton(const QString& text, const QString& tip);

  TeleopController& teleop_;
  QWidget* joints_box_ = nullptr;
  std::vector<JointRow> joint_rows_;
  QPushButton* cartesian_[2][3][2] = {};  ///< [rotate][axis][direction + 1 / 2]
  QPushButton* open_ = nullptr;
  QPushButton* close_ = nullptr;
  QSlider* speed_ = nullptr;
  QComboBox* frame_ = nullptr;
  QLabel* status_ = nullptr;
  int held_key_ = 0;
};

}  // namespace handey
