#include "core/common/json_internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"

namespace handey {
namespace {

// "line 3, column 8" of a byte offset (nlohmann reports the count of bytes read, so the
// offending character is the one at offset - 1).
std::string lineColumn(const std::string& text, std::size_t bytes_read) {
  // At the end of the input bytes_read is one past the text: the position after the last
  // character.
  const std::size_t offending = std::min(bytes_read == 0 ? 0 : bytes_read - 1, text.size());
  std::size_t line = 1;
  std::size_t line_start = 0;
  for (std::size_t i = 0; i < offending; ++i) {
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  const std::size_t column = offending - line_start + 1;
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// `text` with every byte that is not part of a well-formed UTF-8 sequence replaced by '?'.
// nlohmann's parse errors quote the bytes they stopped at as they are, and a message that is
// not valid UTF-8 cannot be written into JSON (a reply on the robot link, the CLI's report).
std::string validUtf8(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(text[i]); };
  for (std::size_t i = 0; i < text.size();) {
    const unsigned char c = byte(i);
    std::size_t length = 0;
    unsigned char low = 0x80, high = 0xBF;  // range of the second byte
    if (c < 0x80) {
      length = 1;
    } else if (c >= 0xC2 && c <= 0xDF) {
      length = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      length = 3;
      if (c == 0xE0) low = 0xA0;   // no overlong forms
      if (c == 0xED) high = 0x9F;  // no surrogates
    } else if (c >= 0xF0 && c <= 0xF4) {
      length = 4;
      if (c == 0xF0) low = 0x90;
      if (c == 0xF4) high = 0x8F;  // nothing above U+10FFFF
    }
    bool ok = length > 0 && i + length <= text.size();
    for (std::size_t k = 1; ok && k < length; ++k) {
      const unsigned char b = byte(i + k);
      ok = k == 1 ? (b >= low && b <= high) : (b >= 0x80 && b <= 0xBF);
    }
    if (ok) {
      out.append(text, i, length);
      i += length;
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

// nlohmann's what() reads "[json.exception.parse_error.101] parse error at line 3, column 8:
// syntax error ..."; keep only the part after the position, which we compute ourselves.
std::string parserDetail(const std::string& what) {
  std::string detail = what;
  if (!detail.empty() && detail[0] == '[') {
    const auto close = detail.find("] ");
    if (close != std::string::npos) detail = detail.substr(close + 2);
  }
  const std::string prefix = "parse error";
  if (detail.compare(0, prefix.size(), prefix) == 0) {
    const auto colon = detail.find(": ");
    if (colon != std::string::npos) detail = detail.substr(colon + 2);
  }
  return detail;
}

// Builds the document like nlohmann's own DOM parser, but also tracks the field path so that
// errors (duplicate keys, overflowing numbers, syntax errors) can say where they are.
class StrictSax : public nlohmann::json_sax<Json> {
 public:
  explicit StrictSax(const std::string& text) : text_(text) {}

  bool null() override { return addValue(Json(nullptr)); }
  bool boolean(bool val) override { return addValue(Json(val)); }
  bool number_integer(number_integer_t val) override { return addValue(Json(val)); }
  bool number_unsigned(number_unsigned_t val) override { return addValue(Json(val)); }
  bool number_float(number_float_t val, const string_t& /*text*/) override {
    return addValue(Json(val));
  }
  bool string(string_t& val) override { return addValue(Json(std::move(val))); }
  bool binary(binary_t& /*val*/) override {
    error_ = "binary values are not JSON";
    return false;
  }
  bool start_object(std::size_t /*elements*/) override {
    if (tooDeep()) return false;
    Json* made = addContainer(Json::object());
    levels_.push_back({made, false, 0, "", {}});
    return true;
  }
  bool key(string_t& val) override {
    Level& level = levels_.back();
    if (!level.keys.insert(val).second) {
      level.key = val;
      error_ = "duplicate key '" + val + "'";
      return false;
    }
    level.key = val;
    return true;
  }
  bool end_object() override { return endContainer(); }
  bool start_array(std::size_t /*elements*/) override {
    if (tooDeep()) return false;
    Json* made = addContainer(Json::array());
    levels_.push_back({made, true, 0, "", {}});
    return true;
  }
  bool end_array() override { return endContainer(); }
  bool parse_error(std::size_t position, const std::string& last_token,
                   const nlohmann::json::exception& ex) override {
    const std::string where = lineColumn(text_, position);
    if (ex.id == 406) {
      error_ = "number '" + last_token + "' is out of range (not a finite double) at " + where;
    } else {
      error_ = "malformed JSON at " + where + ": " + validUtf8(parserDetail(ex.what()));
    }
    return false;
  }

  Json& root() { return root_; }
  const std::string& error() const { return error_; }

  std::string path() const {
    std::string out;
    for (const Level& level : levels_) {
      if (level.is_array) {
        out += "[" + std::to_string(level.next_index) + "]";
      } else if (!level.key.empty()) {
        if (!out.empty()) out += ".";
        out += level.key;
      }
    }
    return out;
  }

 private:
  // No file of ours nests deeper than a few levels; a hostile one must not exhaust the stack
  // of whoever walks or destroys the document.
  bool tooDeep() {
    if (levels_.size() < kMaxJsonDepth) return false;
    error_ = "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels";
    return true;
  }

  struct Level {
    Json* container;
    bool is_array;
    std::size_t next_index;  // arrays: index of the element being read
    std::string key;         // objects: key of the member being read
    std::set<std::string> keys;
  };

  Json* place(Json&& value) {
    if (levels_.empty()) {
      root_ = std::move(value);
      return &root_;
    }
    Level& level = levels_.back();
    if (level.is_array) {
      level.container->push_back(std::move(value));
      return &level.container->back();
    }
    Json& slot = (*level.container)[level.key];
    slot = std::move(value);
    return &slot;
  }
  bool addValue(Json&& value) {
    place(std::move(value));
    finishElement();
    return true;
  }
  Json* addContainer(Json&& value) { return place(std::move(value)); }
  bool endContainer() {
    levels_.pop_back();
    finishElement();
    return true;
  }
  void finishElement() {
    if (!levels_.empty() && levels_.back().is_array) ++levels_.back().next_index;
  }

  const std::string& text_;
  Json root_;
  std::vector<Level> levels_;
  std::string error_;
};

std::string joinAllowed(std::initializer_list<const char*> allowed) {
  std::string out;
  for (const char* key : allowed) {
    if (!out.empty()) out += ", ";
    out += key;
  }
  return out;
}

std::string typeName(const Json& value) {
  if (value.is_number()) return "number";
  return value.type_name();
}

}  // namespace

Json parseJsonStrict(const std::string& text, const std::string& file) {
  if (text.size() > kMaxJsonBytes) {
    throw InputError(file, "",
                     "is " + std::to_string(text.size()) + " bytes, more than the " +
                         std::to_string(kMaxJsonBytes >> 20) + " MiB a JSON document may be");
  }
  StrictSax sax(text);
  bool ok = false;
  try {
    ok = Json::sax_parse(text, &sax, Json::input_format_t::json, true, false);
  } catch (const nlohmann::json::exception& e) {
    // The SAX interface reports errors through parse_error(); this is a safety net.
    throw InputError(file, sax.path(), "malformed JSON: " + validUtf8(e.what()));
  }
  if (!ok) {
    const std::string message = sax.error().empty() ? "malformed JSON" : sax.error();
    throw InputError(file, sax.path(), message);
  }
  return std::move(sax.root());
}

Json readJsonFile(const std::string& path) {
  return parseJsonStrict(readFile(path, kMaxJsonBytes), path);
}

// --- JsonCursor ---

JsonCursor::JsonCursor(const Json& value, std::string file, std::string field)
    : value_(&value), file_(std::move(file)), field_(std::move(field)) {}

std::string JsonCursor::describe() const {
  std::string text = value_->dump();
  constexpr std::size_t kMax = 60;
  if (text.size() > kMax) {
    // Cut before a character, not inside one: the message must stay valid UTF-8.
    std::size_t cut = kMax - 3;
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
    text = text.substr(0, cut) + "...";
  }
  return text;
}

void JsonCursor::fail(const std::string& message) const {
  throw InputError(file_, field_, message);
}

std::string JsonCursor::childField(const std::string& key) const {
  return field_.empty() ? key : field_ + "." + key;
}

std::string JsonCursor::childField(std::size_t index) const {
  return field_ + "[" + std::to_string(index) + "]";
}

void JsonCursor::expectType(bool ok, const char* expected) const {
  if (!ok)
    fail(std::string("expected ") + expected + ", got " + typeName(*value_) +
         (value_->is_null() ? std::string() : " " + describe()));
}

void JsonCursor::expectKeys(std::initializer_list<const char*> allowed) const {
  expectType(value_->is_object(), "an object");
  for (const auto& item : value_->items()) {
    const bool known = std::any_of(allowed.begin(), allowed.end(),
                                   [&](const char* key) { return item.key() == key; });
    if (!known) {
      throw InputError(file_, childField(item.key()),
                       "unknown key '" + item.key() + "' (allowed: " + joinAllowed(allowed) + ")");
    }
  }
}

bool JsonCursor::has(const std::string& key) const {
  return value_->is_object() && value_->contains(key);
}

JsonCursor JsonCursor::require(const std::string& key) const {
  expectType(value_->is_object(), "an object");
  const auto it = value_->find(key);
  if (it == value_->end()) {
    throw InputError(file_, childField(key), "missing required key '" + key + "'");
  }
  return JsonCursor(*it, file_, childField(key));
}

std::optional<JsonCursor> JsonCursor::optional(const std::string& key) const {
  expectType(value_->is_object(), "an object");
  const auto it = value_->find(key);
  if (it == value_->end()) return std::nullopt;
  return JsonCursor(*it, file_, childField(key));
}

std::vector<std::pair<std::string, JsonCursor>> JsonCursor::members() const {
  expectType(value_->is_object(), "an object");
  std::vector<std::pair<std::string, JsonCursor>> out;
  for (const auto& item : value_->items()) {
    out.emplace_back(item.key(), JsonCursor(item.value(), file_, childField(item.key())));
  }
  return out;
}

std::size_t JsonCursor::size() const {
  expectType(value_->is_array(), "an array");
  return value_->size();
}

JsonCursor JsonCursor::at(std::size_t index) const {
  if (index >= size()) {
    fail("index " + std::to_string(index) + " out of range (array of " +
         std::to_string(value_->size()) + ")");
  }
  return JsonCursor((*value_)[index], file_, childField(index));
}

std::vector<JsonCursor> JsonCursor::elements() const {
  const std::size_t n = size();
  std::vector<JsonCursor> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) out.emplace_back((*value_)[i], file_, childField(i));
  return out;
}

std::vector<JsonCursor> JsonCursor::elements(std::size_t count) const {
  const std::size_t n = size();
  if (n != count) {
    fail("expected an array of " + std::to_string(count) + " elements, got " + std::to_string(n) +
         ": " + describe());
  }
  return elements();
}

double JsonCursor::number() const {
  expectType(value_->is_number(), "a number");
  const double v = value_->get<double>();
  // The parser already rejects overflow; this guards documents built in code.
  if (!std::isfinite(v)) fail("number is not finite: " + describe());
  return v;
}

double JsonCursor::positive() const {
  const double v = number();
  if (!(v > 0.0)) fail("must be > 0, got " + describe());
  return v;
}

double JsonCursor::nonNegative() const {
  const double v = number();
  if (!(v >= 0.0)) fail("must be >= 0, got " + describe());
  return v;
}

int JsonCursor::integer() const {
  expectType(value_->is_number(), "an integer");
  if (value_->is_number_unsigned()) {
    const auto v = value_->get<std::uint64_t>();
    if (v > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
      fail("integer out of range: " + describe());
    }
    return static_cast<int>(v);
  }
  if (value_->is_number_integer()) {
    const auto v = value_->get<std::int64_t>();
    if (v > std::numeric_limits<int>::max() || v < std::numeric_limits<int>::min()) {
      fail("integer out of range: " + describe());
    }
    return static_cast<int>(v);
  }
  const double v = value_->get<double>();
  if (!std::isfinite(v) || v != std::floor(v)) fail("expected an integer, got " + describe());
  if (v > std::numeric_limits<int>::max() || v < std::numeric_limits<int>::min()) {
    fail("integer out of range: " + describe());
  }
  return static_cast<int>(v);
}

bool JsonCursor::boolean() const {
  expectType(value_->is_boolean(), "true or false");
  return value_->get<bool>();
}

std::string JsonCursor::string() const {
  expectType(value_->is_string(), "a string");
  return value_->get<std::string>();
}

std::string JsonCursor::nonEmptyString() const {
  std::string s = string();
  if (s.empty()) fail("must not be empty");
  return s;
}

std::vector<double> JsonCursor::numbers() const {
  std::vector<double> out;
  for (const JsonCursor& e : elements()) out.push_back(e.number());
  return out;
}

std::vector<double> JsonCursor::numbers(std::size_t count) const {
  expectType(value_->is_array(), "an array");
  if (value_->size() != count) {
    fail("expected an array of " + std::to_string(count) + " numbers, got " +
         std::to_string(value_->size()) + " elements: " + describe());
  }
  return numbers();
}

Eigen::Vector2d JsonCursor::vec2() const {
  const auto v = numbers(2);
  return {v[0], v[1]};
}

Eigen::Vector3d JsonCursor::vec3() const {
  const auto v = numbers(3);
  return {v[0], v[1], v[2]};
}

Eigen::Vector4d JsonCursor::vec4() const {
  const auto v = numbers(4);
  return {v[0], v[1], v[2], v[3]};
}

Eigen::Vector3d JsonCursor::positiveVec3() const {
  const auto parts = elements(3);
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) out[i] = parts[static_cast<std::size_t>(i)].positive();
  return out;
}

Pose JsonCursor::pose() const {
  expectKeys({"xyz", "rpy", "quat_xyzw"});
  const Eigen::Vector3d xyz = require("xyz").vec3();
  const auto rpy = optional("rpy");
  const auto quat = optional("quat_xyzw");
  if (rpy && quat) fail("give either 'rpy' or 'quat_xyzw', not both");
  if (rpy) return poseFromXyzRpy(xyz, rpy->vec3());
  if (!quat) fail("missing orientation: give 'rpy' [roll, pitch, yaw] or 'quat_xyzw' [x, y, z, w]");
  const Eigen::Vector4d q = quat->vec4();
  if (!(q.norm() > 1e-9)) quat->fail("quaternion has zero length: " + quat->describe());
  return poseFromXyzQuat(xyz, q);
}

// --- writing ---

Json toJson(const Eigen::VectorXd& v) {
  Json out = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) throw std::invalid_argument("cannot write a non-finite number");
    out.push_back(v[i] == 0.0 ? 0.0 : v[i]);  // no "-0.0" in files
  }
  return out;
}

Json toJson(const Eigen::Vector3d& v) { return toJson(Eigen::VectorXd(v)); }

Json toJson(const std::vector<double>& v) {
  return toJson(Eigen::VectorXd(
      Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()))));
}

namespace {

double roundToDigits(double x, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*g", digits, x);
  return std::strtod(buffer, nullptr);
}

// The multiple of pi/12 nearest to x, computed as a person would write it (M_PI / 2, not
// 6 * (M_PI / 12)), so that it is the same double as the literal in a file.
double piMultiple(double x) {
  const long n = std::lround(x / (M_PI / 12));
  for (long d : {12L, 6L, 4L, 3L, 2L}) {
    if (n % d == 0) {
      const long multiple = n / d;  // exact: d divides n
      const long denominator = 12 / d;
      return static_cast<double>(multiple) * M_PI / static_cast<double>(denominator);
    }
  }
  return static_cast<double>(n) * M_PI / 12;
}

double rotationError(const Eigen::Vector3d& rpy, const Eigen::Matrix3d& r) {
  return (poseFromXyzRpy(Eigen::Vector3d::Zero(), rpy).linear() - r).cwiseAbs().maxCoeff();
}

}  // namespace

Json poseToJson(const Pose& pose) {
  const Eigen::Matrix3d r = pose.linear();
  Json out = Json::object();
  out["xyz"] = toJson(Eigen::VectorXd(pose.translation()));
  const Eigen::Vector3d rpy = rpyFromRotation(r);
  const double error = rpy.allFinite() ? rotationError(rpy, r) : INFINITY;
  const Eigen::Quaterniond q(r);
  const double quat_error = (q.normalized().toRotationMatrix() - r).cwiseAbs().maxCoeff();
  // Either form holds a rotation to a few 1e-16; roll-pitch-yaw is easier to read and edit.
  if (error <= 1e-15 || error <= quat_error) {
    // Angles read from a file ("rpy": [0.1, 0, 1.5707963267948966]) come back from the
    // matrix as 0.10000000000000005, -1.5707963267948963...: prefer short decimals and exact
    // multiples of pi/12 when they give the rotation at least as exactly, so that a saved file
    // stays readable and saving it again changes nothing.
    Eigen::Vector3d best = rpy;
    const double tolerance = std::max(error, 1e-16);
    for (int k = 0; k < 3; ++k) {
      std::vector<double> candidates = {piMultiple(rpy[k])};
      for (int digits : {6, 9, 12, 15}) candidates.push_back(roundToDigits(rpy[k], digits));
      for (double candidate : candidates) {
        Eigen::Vector3d trial = best;
        trial[k] = candidate;
        if (rotationError(trial, r) <= tolerance) {
          best = trial;
          break;
        }
      }
    }
    out["rpy"] = toJson(Eigen::VectorXd(best));
  } else {
    // Near gimbal lock roll-pitch-yaw cannot hold the rotation to full precision.
    out["quat_xyzw"] = toJson(Eigen::VectorXd(Eigen::Vector4d(q.x(), q.y(), q.z(), q.w())));
  }
  return out;
}

namespace {

constexpr std::size_t kLineWidth = 100;

std::string scalarText(const Json& value) {
  if (value.is_number_float() && !std::isfinite(value.get<double>())) {
    throw std::invalid_argument("cannot write a non-finite number");
  }
  return value.dump();
}

std::string oneLine(const Json& value) {
  if (value.is_object()) {
    if (value.empty()) return "{}";
    std::string out = "{";
    bool first = true;
    for (const auto& item : value.items()) {
      if (!first) out += ", ";
      first = false;
      out += Json(item.key()).dump() + ": " + oneLine(item.value());
    }
    return out + "}";
  }
  if (value.is_array()) {
    if (value.empty()) return "[]";
    std::string out = "[";
    bool first = true;
    for (const auto& element : value) {
      if (!first) out += ", ";
      first = false;
      out += oneLine(element);
    }
    return out + "]";
  }
  return scalarText(value);
}

// `used` is how many columns the line holds before the value (indent plus key).
void writeValue(const Json& value, std::size_t indent, std::size_t used, bool top,
                std::string& out) {
  if (!value.is_structured() || value.empty()) {
    out += oneLine(value);
    return;
  }
  if (!top) {
    const std::string flat = oneLine(value);
    if (used + flat.size() + 1 <= kLineWidth) {  // +1 for a trailing comma
      out += flat;
      return;
    }
  }
  const std::string pad(indent + 2, ' ');
  const bool is_object = value.is_object();
  out += is_object ? "{\n" : "[\n";
  std::size_t i = 0;
  for (const auto& item : value.items()) {
    out += pad;
    std::size_t line = pad.size();
    if (is_object) {
      const std::string key = Json(item.key()).dump() + ": ";
      out += key;
      line += key.size();
    }
    writeValue(item.value(), indent + 2, line, false, out);
    if (++i < value.size()) out += ",";
    out += "\n";
  }
  out += std::string(indent, ' ') + (is_object ? "}" : "]");
}

}  // namespace

std::string formatJson(const Json& value) {
  std::string out;
  writeValue(value, 0, 0, true, out);
  out += "\n";
  return out;
}

}  // namespace handey
