#pragma once
// The scene file format "handey-scene/1" (*.scene.json). See README.md, section "Scene file".

#include <string>

#include "core/world/scene.hpp"

namespace handey {

/// Bodies lie within this distance (m) of the world's origin, along each axis.
inline constexpr double kMaxSceneCoordinate = 1000.0;

/// Loads a scene file and every mesh it names. Throws InputError naming the file and the
/// field (e.g. "bodies[2].pose.xyz[1]") on any bad input: malformed JSON, unknown keys,
/// missing fields, non-finite numbers, unknown roles, duplicate names, missing meshes.
Scene loadScene(const std::string& path);

/// Parses scene JSON text; `path` names it in messages and fixes the base folder.
Scene parseScene(const std::string& json_text, const std::string& path);

/// The scene as JSON text; relative paths are written relative to `target_dir`.
std::string sceneToJson(const Scene& scene, const std::string& target_dir);

/// Saves atomically (temporary file, then rename); relative paths rewritten for the new place.
void saveScene(const Scene& scene, const std::string& path);

}  // namespace handey
