#pragma once
// A combo box for a narrow dock: it may shrink below its longest item.

class QComboBox;
class QWidget;

namespace handey {

QComboBox* compactCombo(QWidget* parent);

}  // namespace handey
