#pragma once
// Where the bundled models are: models/ under the current folder, else the source tree the
// program was built from.

#include <QString>

namespace handey {

/// The models folder: ./models if it holds scenes/, else the one of the source tree.
QString modelsDir();
/// models/scenes/figure1.scene.json in modelsDir().
QString defaultScenePath();

}  // namespace handey
