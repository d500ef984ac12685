#pragma once
// Robot > Connect: where the robot controller listens (host:port), the file holding the shared
// token, and whether a controller off this machine may be reached. The values are handed to
// RobotConnectionController::connectTo; the dialog itself connects nothing.

#include <QDialog>
#include <QString>

class QCheckBox;
class QDoubleSpinBox;
class QLineEdit;

namespace handey {

class RobotConnectDialog : public QDialog {
  Q_OBJECT

 public:
  explicit RobotConnectDialog(QWidget* parent = nullptr);

  QString address() const;
  QString tokenFile() const;
  bool allowRemote() const;
  /// The controller's wall-clock seconds per robot second (how long a move's reply may take).
  double timeScale() const;

  void setAddress(const QString& address);
  void setTokenFile(const QString& path);
  void setAllowRemote(bool allow);
  void setTimeScale(double scale);

 private:
  QLineEdit* address_ = nullptr;
  QLineEdit* token_file_ = nullptr;
  QCheckBox* allow_remote_ = nullptr;
  QDoubleSpinBox* time_scale_ = nullptr;
};

}  // namespace handey
