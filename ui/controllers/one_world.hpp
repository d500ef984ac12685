#pragma once
// One world after an execution: the world an execution leaves (PlanController::world(), parts
// moved, the arm where it stopped) becomes the workcell's current world (WorkcellController::
// adoptWorld), which every panel reads: the 3-D view, perception's acquire and locate, the
// next plan, partial requests and the monitor (through WorkcellController::worldChanged). The
// window wires this once; tests wire the same controllers without a window.

#include <QMetaObject>

namespace handey {

class PlanController;
class WorkcellController;

/// Connects the two; returns the connection (disconnect to undo).
QMetaObject::Connection shareExecutedWorld(WorkcellController& workcell, PlanController& plans);

}  // namespace handey
