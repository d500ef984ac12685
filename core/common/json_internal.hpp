#pragma once
// Strict reading and tidy writing of the project's JSON files (scene, task, plan, camera).
// Internal: includes nlohmann::json, so only .cpp files may include this header.
//
// Reading: parseJsonStrict() rejects malformed text, duplicate keys and numbers that overflow
// to infinity, reporting "line L, column C" and the field path. A JsonCursor then walks the
// document; every accessor checks the type, the length or the range and throws
// handey::InputError(file, field, message) with the field path ("bodies[2].pose.xyz[1]") and
// the offending value, so a typo in a file never passes silently.

#include <Eigen/Core>
#include <cstddef>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/common/pose.hpp"

namespace handey {

/// Key order is kept, so written files list keys in the order the writer chose.
using Json = nlohmann::ordered_json;

/// Documents larger than this, or nested deeper, are refused (InputError) before they are
/// read whole or walked.
inline constexpr std::size_t kMaxJsonBytes = std::size_t{256} << 20;
inline constexpr std::size_t kMaxJsonDepth = 64;

/// Parses JSON text. `file` names it in messages. Throws InputError on malformed text (with
/// line and column), duplicate keys, and numbers too large for a double (1e999).
Json parseJsonStrict(const std::string& text, const std::string& file);
/// readFile() + parseJsonStrict().
Json readJsonFile(const std::string& path);

/// A position in a parsed document: the value, the file it came from and its field path.
/// Cheap to copy (holds a pointer to the value; the document must outlive the cursor).
class JsonCursor {
 public:
  JsonCursor(const Json& value, std::string file, std::string field = "");

  const Json& json() const { return *value_; }
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  /// The value as short JSON text for messages (long values are cut).
  std::string describe() const;

  /// Throws InputError(file, field, message).
  [[noreturn]] void fail(const std::string& message) const;

  // --- objects ---
  /// Fails unless the value is an object whose keys are all in `allowed`.
  void expectKeys(std::initializer_list<const char*> allowed) const;
  bool has(const std::string& key) const;
  /// The member `key`; fails (naming the key) when it is absent.
  JsonCursor require(const std::string& key) const;
  /// The member `key`, or nothing when absent (null is not "absent": it fails as a type
  /// error in the accessor).
  std::optional<JsonCursor> optional(const std::string& key) const;
  /// All members of an object, in file order.
  std::vector<std::pair<std::string, JsonCursor>> members() const;

  // --- arrays ---
  std::size_t size() const;
  JsonCursor at(std::size_t index) const;
  std::vector<JsonCursor> elements() const;
  /// Fails unless the array has exactly `count` elements.
  std::vector<JsonCursor> elements(std::size_t count) const;

  // --- scalars ---
  /// A finite number (integer or floating point).
  double number() const;
  double positive() const;     ///< number > 0
  double nonNegative() const;  ///< number >= 0
  /// An integer (a floating-point value is accepted when it is integral: 640.0).
  int integer() const;
  bool boolean() const;
  std::string string() const;
  std::string nonEmptyString() const;

  // --- fixed-length arrays of finite numbers ---
  std::vector<double> numbers() const;
  std::vector<double> numbers(std::size_t count) const;
  Eigen::Vector2d vec2() const;
  Eigen::Vector3d vec3() const;
  Eigen::Vector4d vec4() const;
  /// vec3() with every component > 0 (box sizes).
  Eigen::Vector3d positiveVec3() const;

  /// A Pose object: {"xyz": [3], "rpy": [3]} or {"xyz": [3], "quat_xyzw": [4]} (exactly one
  /// of rpy and quat_xyzw; a zero quaternion fails; others are normalised).
  Pose pose() const;

 private:
  std::string childField(const std::string& key) const;
  std::string childField(std::size_t index) const;
  void expectType(bool ok, const char* expected) const;

  const Json* value_;
  std::string file_;
  std::string field_;
};

// --- writing ---

/// [x, y, z] etc. Throws std::invalid_argument on a non-finite entry: files never hold NaN.
Json toJson(const Eigen::VectorXd& v);
Json toJson(const Eigen::Vector3d& v);
Json toJson(const std::vector<double>& v);
/// {"xyz", "rpy"} when the roll-pitch-yaw angles reproduce the rotation to 1e-15 (all but
/// near-gimbal-lock rotations), otherwise {"xyz", "quat_xyzw"}. Numbers are written with the
/// shortest text that reads back to the same double (up to 17 significant digits), so a
/// write/read round trip is exact up to the rotation conversion (matrix entries within
/// about 1e-15). Angles that were short decimals stay short ([0.1, 0, 1.5]).
Json poseToJson(const Pose& pose);

/// Pretty JSON text for files people read and edit: 2-space indent, a container on one line
/// when it fits in 100 columns (so vectors and poses stay compact), a final newline.
/// Throws std::invalid_argument on a non-finite number (nlohmann would write null).
std::string formatJson(const Json& value);

}  // namespace handey
