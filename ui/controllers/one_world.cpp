#include "ui/controllers/one_world.hpp"

#include <QObject>

#include "core/common/digest.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {

QMetaObject::Connection shareExecutedWorld(WorkcellController& workcell, PlanController& plans) {
  return QObject::connect(&plans, &PlanController::worldChanged, &workcell, [&workcell, &plans] {
    // Only an execution moves the plan controller's world away from the workcell's; the
    // other changes (a scene loaded, the same world set again) leave the two equal.
    if (plans.state() != PlanController::State::Executed || plans.world() == nullptr ||
        !workcell.hasScene()) {
      return;
    }
    if (sceneFingerprint(*plans.world()) == sceneFingerprint(workcell.scene())) return;
    workcell.adoptWorld(*plans.world());
  });
}

}  // namespace handey
