#include "ui/widgets/robot_connect_dialog.hpp"

#include <QCheckBox>
#include <QDialogButtonBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QLineEdit>
#include <QPushButton>

namespace handey {

RobotConnectDialog::RobotConnectDialog(QWidget* parent) : QDialog(parent) {
  setWindowTitle(tr("Connect to a robot controller"));
  setObjectName("RobotConnectDialog");
  auto* form = new QFormLayout(this);
  address_ = new QLineEdit(QString("127.0.0.1:30100"), this);
  address_->setObjectName("RobotAddress");
  address_->setToolTip(tr("HOST:PORT of the controller (handey-robotd or the cell's bridge)"));
  form->addRow(tr("Address"), address_);

  token_file_ = new QLineEdit(this);
  token_file_->setObjectName("RobotTokenFile");
  token_file_->setToolTip(
      tr("A file (mode 0600) whose first line is the shared token: 32 or more random characters "
         "(handey-robotd --new-token FILE makes one)"));
  auto* browse = new QPushButton(tr("Browse..."), this);
  browse->setToolTip(tr("Choose the token file"));
  connect(browse, &QPushButton::clicked, this, [this] {
    const QString path = QFileDialog::getOpenFileName(this, tr("Token file"), token_file_->text());
    if (!path.isEmpty()) token_file_->setText(path);
  });
  auto* token_row = new QHBoxLayout();
  token_row->addWidget(token_file_, 1);
  token_row->addWidget(browse);
  form->addRow(tr("Token file"), token_row);

  allow_remote_ = new QCheckBox(tr("Allow a controller on another machine"), this);
  allow_remote_->setObjectName("RobotAllowRemote");
  allow_remote_->setToolTip(tr("Off: only this machine (loopback) is reached"));
  form->addRow(QString(), allow_remote_);

  time_scale_ = new QDoubleSpinBox(this);
  time_scale_->setObjectName("RobotTimeScale");
  time_scale_->setRange(0.001, 100.0);
  time_scale_->setDecimals(3);
  time_scale_->setValue(1.0);
  time_scale_->setToolTip(
      tr("The controller's wall-clock seconds per robot second (1 for a real arm)"));
  form->addRow(tr("Time scale"), time_scale_);

  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, this);
  buttons->button(QDialogButtonBox::Ok)->setText(tr("Connect"));
  connect(buttons, &QDialogButtonBox::accepted, this, &QDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, this, &QDialog::reject);
  form->addRow(buttons);
}

QString RobotConnectDialog::address() const { return address_->text().trimmed(); }
QString RobotConnectDialog::tokenFile() const { return token_file_->text().trimmed(); }
bool RobotConnectDialog::allowRemote() const { return allow_remote_->isChecked(); }
double RobotConnectDialog::timeScale() const { return time_scale_->value(); }

void RobotConnectDialog::setAddress(const QString& address) { address_->setText(address); }
void RobotConnectDialog::setTokenFile(const QString& path) { token_file_->setText(path); }
void RobotConnectDialog::setAllowRemote(bool allow) { allow_remote_->setChecked(allow); }
void RobotConnectDialog::setTimeScale(double scale) { time_scale_->setValue(scale); }

}  // namespace handey
