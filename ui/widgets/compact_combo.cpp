#include "ui/widgets/compact_combo.hpp"

#include <QComboBox>

namespace handey {

QComboBox* compactCombo(QWidget* parent) {
  auto* box = new QComboBox(parent);
  box->setSizeAdjustPolicy(QComboBox::AdjustToMinimumContentsLengthWithIcon);
  box->setMinimumContentsLength(4);
  return box;
}

}  // namespace handey
