#pragma once
// Toolbar icons drawn with QPainter (no image files or SVG plugin needed): a small cube with
// the face the camera looks at highlighted, a fit-to-view frame, the V-area.

#include <QIcon>

#include "ui/render/scene_renderer.hpp"

namespace handey {

QIcon viewIcon(StandardView view);
QIcon fitViewIcon();

}  // namespace handey
