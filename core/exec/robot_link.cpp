#include "core/exec/robot_link.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/common/json_internal.hpp"
#include "core/exec/tcp_line.hpp"

namespace handey {
namespace {

// Depth maps travel as 16-bit little-endian samples of kDepthUnitMm, base64-encoded: 0.6 MB
// for 640 x 480 instead of 3 MB of JSON numbers, and the same 0.1 mm the PNG files keep.
constexpr double kDepthUnitMm = 0.1;
constexpr const char* kBase64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string base64Encode(const std::vector<std::uint8_t>& bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::uint32_t b0 = bytes[i];
    const std::uint32_t b1 = i + 1 < bytes.size() ? bytes[i + 1] : 0;
    const std::uint32_t b2 = i + 2 < bytes.size() ? bytes[i + 2] : 0;
    const std::uint32_t triple = (b0 << 16) | (b1 << 8) | b2;
    out += kBase64[(triple >> 18) & 63];
    out += kBase64[(triple >> 12) & 63];
    out += i + 1 < bytes.size() ? kBase64[(triple >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kBase64[triple & 63] : '=';
  }
  return out;
}

// Empty optional for text that is not canonical base64.
std::optional<std::vector<std::uint8_t>> base64Decode(const std::string& text) {
  if (text.size() % 4 != 0) return std::nullopt;
  std::array<int, 256> value;
  value.fill(-1);
  for (int k = 0; k < 64; ++k) value[static_cast<unsigned char>(kBase64[k])] = k;
  std::vector<std::uint8_t> out;
  out.reserve(text.size() / 4 * 3);
  for (std::size_t i = 0; i < text.size(); i += 4) {
    int pad = 0;
    std::uint32_t triple = 0;
    for (int j = 0; j < 4; ++j) {
      const char c = text[i + j];
      int v = 0;
      if (c == '=') {
        // Padding only in the last group, only at its end.
        if (i + 4 != text.size() || j < 2) return std::nullopt;
        ++pad;
      } else {
        if (pad > 0) return std::nullopt;
        v = value[static_cast<unsigned char>(c)];
        if (v < 0) return std::nullopt;
      }
      triple = (triple << 6) | static_cast<std::uint32_t>(v);
    }
    out.push_back(static_cast<std::uint8_t>(triple >> 16));
    if (pad < 2) out.push_back(static_cast<std::uint8_t>(triple >> 8));
    if (pad < 1) out.push_back(static_cast<std::uint8_t>(triple));
  }
  return out;
}

Json cameraToJson(const CameraModel& c) {
  return Json{{"width", c.width},
              {"height", c.height},
              {"fx", c.fx},
              {"fy", c.fy},
              {"cx", c.cx},
              {"cy", c.cy},
              {"min_range", c.min_range},
              {"max_range", c.max_range},
              {"pose", poseToJson(c.pose)}};
}

CameraModel cameraFromJson(const JsonCursor& j) {
  j.expectKeys({"width", "height", "fx", "fy", "cx", "cy", "min_range", "max_range", "pose"});
  CameraModel c;
  c.width = j.require("width").integer();
  c.height = j.require("height").integer();
  if (c.width < 1 || c.height < 1 || c.width > 8192 || c.height > 8192) {
    j.require("width").fail("image size " + std::to_string(c.width) + " x " +
                            std::to_string(c.height) + " is outside 1..8192");
  }
  c.fx = j.require("fx").positive();
  c.fy = j.require("fy").positive();
  c.cx = j.require("cx").number();
  c.cy = j.require("cy").number();
  c.min_range = j.require("min_range").nonNegative();
  c.max_range = j.require("max_range").positive();
  c.pose = j.require("pose").pose();
  return c;
}

Json depthToJson(const DepthMap& map) {
  std::vector<std::uint8_t> bytes;
  bytes.reserve(map.data().size() * 2);
  for (const float d : map.data()) {
    const double units = std::round(static_cast<double>(d) * 1000.0 / kDepthUnitMm);
    // Depth beyond 6.5 m does not fit 16 bits: no return, as the range finder would report.
    const std::uint16_t v = (std::isfinite(units) && units > 0 && units <= 65535)
                                ? static_cast<std::uint16_t>(units)
                                : 0;
    bytes.push_back(static_cast<std::uint8_t>(v & 0xff));
    bytes.push_back(static_cast<std::uint8_t>(v >> 8));
  }
  return Json{{"camera", cameraToJson(map.camera())},
              {"unit_mm", kDepthUnitMm},
              {"data_b64", base64Encode(bytes)}};
}

DepthMap depthFromJson(const JsonCursor& j) {
  j.expectKeys({"camera", "unit_mm", "data_b64"});
  DepthMap map(cameraFromJson(j.require("camera")));
  const double unit_mm = j.require("unit_mm").positive();
  const JsonCursor data = j.require("data_b64");
  const auto bytes = base64Decode(data.string());
  if (!bytes) data.fail("is not base64 text");
  if (bytes->size() != map.data().size() * 2) {
    data.fail("holds " + std::to_string(bytes->size()) + " bytes, the camera's " +
              std::to_string(map.width()) + " x " + std::to_string(map.height()) +
              " 16-bit samples need " + std::to_string(map.data().size() * 2));
  }
  for (std::size_t k = 0; k < map.data().size(); ++k) {
    const unsigned v = (*bytes)[2 * k] | (static_cast<unsigned>((*bytes)[2 * k + 1]) << 8);
    map.data()[k] = static_cast<float>(v * unit_mm / 1000.0);
  }
  return map;
}

// One line of the protocol. Text that is not valid UTF-8 (an error message quoting the bytes
// of a malformed request, a token read from a file) goes out with U+FFFD in place of the bad
// bytes: nlohmann's strict default would throw, and the controller would drop the session
// instead of answering.
std::string lineText(const Json& j) {
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

Json vectorJson(const Eigen::VectorXd& v, const std::string& field) {
  if (!v.allFinite()) throw InputError("robot link", field, "is not finite");
  return toJson(v);
}

// A joint vector: 1..32 finite numbers.
Eigen::VectorXd jointsFrom(const JsonCursor& j) {
  const std::vector<double> values = j.numbers();
  if (values.empty() || values.size() > 32) {
    j.fail("must hold 1 to 32 joint values, got " + std::to_string(values.size()));
  }
  return Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

void checkLength(const std::string& line, std::size_t limit, const std::string& source) {
  if (line.size() > limit) {
    throw InputError(source, "line",
                     "is " + std::to_string(line.size()) + " bytes, more than the limit of " +
                         std::to_string(limit));
  }
}

long long idFrom(const JsonCursor& root) {
  const auto id = root.optional("id");
  if (!id) return 0;
  const double v = id->number();
  if (v != std::floor(v) || std::fabs(v) > 9.0e15) id->fail("must be an integer");
  return static_cast<long long>(v);
}

}  // namespace

const char* toString(LinkRequest::Command command) {
  switch (command) {
    case LinkRequest::Command::Hello:
      return "hello";
    case LinkRequest::Command::State:
      return "state";
    case LinkRequest::Command::MoveJoints:
      return "move_joints";
    case LinkRequest::Command::Gripper:
      return "gripper";
    case LinkRequest::Command::AcquireDepth:
      return "acquire_depth";
    case LinkRequest::Command::Servo:
      return "servo";
    case LinkRequest::Command::Stop:
      return "stop";
  }
  return "?";
}

std::string formatLinkRequest(const LinkRequest& request) {
  Json j{{"id", request.id}, {"token", request.token}, {"cmd", toString(request.command)}};
  if (request.command == LinkRequest::Command::MoveJoints) {
    Json path = Json::array();
    for (std::size_t k = 0; k < request.path.size(); ++k) {
      path.push_back(vectorJson(request.path[k], "path[" + std::to_string(k) + "]"));
    }
    j["path"] = std::move(path);
    for (const double t : request.times) {
      if (!std::isfinite(t)) throw InputError("robot link", "times", "holds a non-finite time");
    }
    j["times"] = request.times;
  } else if (request.command == LinkRequest::Command::Servo) {
    j["qdot"] = vectorJson(request.qdot, "qdot");
  } else if (request.command == LinkRequest::Command::Gripper) {
    if (!std::isfinite(request.opening)) throw InputError("robot link", "opening", "is not finite");
    j["opening"] = request.opening;
  }
  return lineText(j);
}

std::string formatLinkReply(const LinkReply& reply) {
  Json j{{"id", reply.id}, {"ok", reply.ok}};
  if (!reply.ok) {
    j["error"] = reply.error;
    return lineText(j);
  }
  if (!reply.robot.empty()) {
    j["robot"] = reply.robot;
    j["protocol"] = kRobotLinkProtocol;
  }
  j["q"] = vectorJson(reply.q, "q");
  if (!std::isfinite(reply.opening)) throw InputError("robot link", "opening", "is not finite");
  j["opening"] = reply.opening;
  if (reply.holding) j["holding"] = *reply.holding;
  if (!reply.lease.empty()) j["lease"] = reply.lease;
  if (reply.qdot.size() > 0) j["qdot"] = vectorJson(reply.qdot, "qdot");
  if (!reply.servo_note.empty()) j["servo_note"] = reply.servo_note;
  if (reply.depth) j["depth"] = depthToJson(*reply.depth);
  return lineText(j);
}

LinkRequest parseLinkRequest(const std::string& line, const std::string& source) {
  checkLength(line, kRobotLinkMaxRequestBytes, source);
  const Json doc = parseJsonStrict(line, source);
  const JsonCursor root(doc, source);
  root.expectKeys({"id", "token", "cmd", "path", "times", "opening", "qdot"});
  LinkRequest out;
  out.id = idFrom(root);
  out.token = root.require("token").string();
  const JsonCursor cmd = root.require("cmd");
  const std::string name = cmd.string();
  const auto forbid = [&](const char* key) {
    if (root.has(key)) root.require(key).fail("is not a field of '" + name + "'");
  };
  if (name == "hello" || name == "state" || name == "acquire_depth" || name == "stop") {
    out.command = name == "hello"   ? LinkRequest::Command::Hello
                  : name == "state" ? LinkRequest::Command::State
                  : name == "stop"  ? LinkRequest::Command::Stop
                                    : LinkRequest::Command::AcquireDepth;
    forbid("path");
    forbid("times");
    forbid("opening");
    forbid("qdot");
  } else if (name == "servo") {
    out.command = LinkRequest::Command::Servo;
    forbid("path");
    forbid("times");
    forbid("opening");
    const JsonCursor qdot = root.require("qdot");
    out.qdot = jointsFrom(qdot);
    if (out.qdot.cwiseAbs().maxCoeff() > kRobotLinkMaxServoSpeed) {
      qdot.fail("holds a speed beyond " +
                std::to_string(static_cast<int>(kRobotLinkMaxServoSpeed)) + " rad/s");
    }
  } else if (name == "gripper") {
    out.command = LinkRequest::Command::Gripper;
    forbid("path");
    forbid("times");
    forbid("qdot");
    out.opening = root.require("opening").nonNegative();
  } else if (name == "move_joints") {
    out.command = LinkRequest::Command::MoveJoints;
    forbid("opening");
    forbid("qdot");
    const JsonCursor path = root.require("path");
    if (path.size() < 1 || path.size() > kRobotLinkMaxWaypoints) {
      path.fail("must hold 1 to " + std::to_string(kRobotLinkMaxWaypoints) + " waypoints, got " +
                std::to_string(path.size()));
    }
    for (const JsonCursor& w : path.elements()) {
      out.path.push_back(jointsFrom(w));
      if (out.path.back().size() != out.path.front().size()) {
        w.fail("has " + std::to_string(out.path.back().size()) + " joints, the first waypoint " +
               std::to_string(out.path.front().size()));
      }
    }
    const JsonCursor times = root.require("times");
    out.times = times.numbers(out.path.size());
    for (std::size_t k = 0; k < out.times.size(); ++k) {
      if (out.times[k] < 0 || (k > 0 && out.times[k] < out.times[k - 1])) {
        times.at(k).fail("times must be non-negative and non-decreasing");
      }
      if (out.times[k] > kRobotLinkMaxMoveSeconds) {
        times.at(k).fail("is " + std::to_string(out.times[k]) + " s: a move lasts at most " +
                         std::to_string(static_cast<int>(kRobotLinkMaxMoveSeconds)) + " s");
      }
    }
  } else {
    cmd.fail("unknown command '" + name +
             "' (hello, state, move_joints, gripper, acquire_depth, servo, stop)");
  }
  return out;
}

LinkReply parseLinkReply(const std::string& line, const std::string& source) {
  checkLength(line, kRobotLinkMaxReplyBytes, source);
  const Json doc = parseJsonStrict(line, source);
  const JsonCursor root(doc, source);
  root.expectKeys({"id", "ok", "error", "robot", "protocol", "q", "opening", "holding", "lease",
                   "qdot", "servo_note", "depth"});
  LinkReply out;
  out.id = idFrom(root);
  out.ok = root.require("ok").boolean();
  if (!out.ok) {
    out.error = root.require("error").string();
    return out;
  }
  if (const auto robot = root.optional("robot")) {
    out.robot = robot->string();
    const JsonCursor protocol = root.require("protocol");
    if (protocol.string() != kRobotLinkProtocol) {
      protocol.fail("the controller speaks '" + protocol.string() + "', this workstation '" +
                    kRobotLinkProtocol + "'");
    }
  }
  out.q = jointsFrom(root.require("q"));
  out.opening = root.require("opening").nonNegative();
  if (const auto holding = root.optional("holding")) out.holding = holding->boolean();
  if (const auto lease = root.optional("lease")) {
    out.lease = lease->string();
    if (out.lease != "held" && out.lease != "taken" && out.lease != "free") {
      lease->fail("must be \"held\", \"taken\" or \"free\", got \"" + out.lease + "\"");
    }
  }
  if (const auto qdot = root.optional("qdot")) out.qdot = jointsFrom(*qdot);
  if (const auto note = root.optional("servo_note")) out.servo_note = note->string();
  if (const auto depth = root.optional("depth")) out.depth = depthFromJson(*depth);
  return out;
}

bool isLoopbackHost(const std::string& host) {
  if (host == "localhost") return true;
  // Numeric only, never resolved: a dotted quad in 127.0.0.0/8 whose every part is 0-255
  // ("127.0.0.999" is not an address, and a resolver might make it one), or the IPv6
  // loopback.
  in_addr v4{};
  if (::inet_pton(AF_INET, host.c_str(), &v4) == 1) {
    return (ntohl(v4.s_addr) >> 24) == 127;
  }
  in6_addr v6{};
  if (::inet_pton(AF_INET6, host.c_str(), &v6) == 1) {
    return IN6_IS_ADDR_LOOPBACK(&v6) != 0;
  }
  return false;
}

std::string linkTokenProblem(const std::string& token) {
  if (token.empty()) return "the robot link needs a shared token";
  bool lower = false, upper = false, digit = false, other = false;
  std::array<bool, 256> seen{};
  int distinct = 0;
  for (const char c : token) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x21 || u > 0x7e) return "the token may hold printable ASCII characters only";
    lower = lower || std::islower(u);
    upper = upper || std::isupper(u);
    digit = digit || std::isdigit(u);
    other = other || !std::isalnum(u);
    if (!seen[u]) ++distinct, seen[u] = true;
  }
  const int alphabet = (lower ? 26 : 0) + (upper ? 26 : 0) + (digit ? 10 : 0) + (other ? 32 : 0);
  const double bits = static_cast<double>(token.size()) * std::log2(static_cast<double>(alphabet));
  if (bits + 1e-9 < kRobotLinkMinTokenBits || distinct < 8) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "the token carries about %.0f bits (%zu characters, %d distinct), fewer than "
                  "the %d the link needs: use 32 or more random characters (handey-robotd "
                  "--new-token FILE makes one)",
                  bits, token.size(), distinct, kRobotLinkMinTokenBits);
    return text;
  }
  return "";
}

std::string newLinkToken() {
  std::array<std::uint8_t, 32> bytes{};
  std::FILE* random = std::fopen("/dev/urandom", "rb");
  const bool read =
      random != nullptr && std::fread(bytes.data(), 1, bytes.size(), random) == bytes.size();
  if (random != nullptr) std::fclose(random);
  if (!read) throw LinkError("cannot read /dev/urandom for a new token");
  std::string token = base64Encode(std::vector<std::uint8_t>(bytes.begin(), bytes.end()));
  // base64url, no padding: no character a shell or a URL treats specially.
  for (char& c : token) c = c == '+' ? '-' : c == '/' ? '_' : c;
  while (!token.empty() && token.back() == '=') token.pop_back();
  return token;
}

std::string readLinkToken(const std::string& path, const std::string& field) {
  // A token is one short line: read at most 4 KiB of a regular file (never a device or pipe).
  std::string text;
  try {
    text = readFile(path, 4096);
  } catch (const InputError& e) {
    throw InputError(path, field, e.detail());
  }
  std::string token = text.substr(0, text.find('\n'));
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
  if (token.empty()) throw InputError(path, field, "the first line (the token) is empty");
  if (const std::string weak = linkTokenProblem(token); !weak.empty()) {
    throw InputError(path, field, weak);
  }
  // A secret others can read is no secret: the file must be the owner's alone.
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw InputError(path, field,
                     std::string("is readable or writable by others (mode ") + mode +
                         "): make it the owner's alone (chmod 600)");
  }
  return token;
}

std::pair<std::string, int> parseRobotAddress(const std::string& text, const std::string& field) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) {
    throw InputError("", field, "'" + text + "' is not HOST:PORT");
  }
  std::string host = text.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  const std::string digits = text.substr(colon + 1);
  if (digits.size() > 5 ||
      !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    throw InputError("", field, "'" + text + "' has no valid port");
  }
  const int port = std::stoi(digits);
  if (port < 1 || port > 65535) {
    throw InputError("", field, "'" + text + "': port " + digits + " is outside 1..65535");
  }
  return {host, port};
}

}  // namespace handey
