#include "core/exec/robot_link_server.hpp"

#include <chrono>
#include <cmath>
#include <thread>

#include "core/common/error.hpp"
#include "core/exec/robot_link.hpp"
#include "core/exec/tcp_line.hpp"

namespace handey {
namespace {

constexpr std::chrono::milliseconds kPoll{50};

// Compares without an early exit, so the reply time does not tell how much of a guess was right.
bool sameToken(const std::string& a, const std::string& b) {
  unsigned diff = a.size() == b.size() ? 0u : 1u;
  for (std::size_t k = 0; k < a.size(); ++k) {
    diff |= static_cast<unsigned char>(a[k]) ^ static_cast<unsigned char>(k < b.size() ? b[k] : 0);
  }
  return diff == 0;
}

}  // namespace

RobotServer::RobotServer(RobotDriver& robot, RobotServerOptions options)
    : robot_(robot), options_(std::move(options)) {
  if (options_.token.size() < 8) {
    throw InputError("", "token", "the robot link needs a shared token of at least 8 characters");
  }
  if (!options_.allow_remote && !isLoopbackHost(options_.host)) {
    throw InputError("", "host",
                     "'" + options_.host +
                         "' is not this machine: listening beyond loopback needs allow_remote");
  }
  if (!std::isfinite(options_.time_scale) || options_.time_scale < 0) {
    throw InputError("", "time_scale", "must be a number >= 0");
  }
  listener_ = std::make_unique<TcpListener>(options_.host, options_.port);
}

RobotServer::~RobotServer() = default;

int RobotServer::port() const { return listener_->port(); }

void RobotServer::log(const std::string& message) const {
  if (!options_.log) return;
  // No token ever reaches the log, even one a malformed request echoed into an error.
  std::string text = message;
  if (!options_.token.empty()) {
    for (size_t at = text.find(options_.token); at != std::string::npos;
         at = text.find(options_.token, at)) {
      text.replace(at, options_.token.size(), "<token>");
    }
  }
  options_.log(text);
}

std::string RobotServer::handle(const std::string& line, bool& close,
                                const std::atomic<bool>* stop) {
  close = false;
  LinkReply reply;
  LinkRequest request;
  try {
    request = parseLinkRequest(line);
  } catch (const InputError& e) {
    reply.error = std::string("malformed request: ") + e.what();
    log(reply.error);
    return formatLinkReply(reply);
  }
  reply.id = request.id;
  if (!sameToken(request.token, options_.token)) {
    reply.error = "unauthorized: wrong token";
    close = true;
    log("refused a request with a wrong token; connection closed");
    return formatLinkReply(reply);
  }
  try {
    switch (request.command) {
      case LinkRequest::Command::Hello:
        reply.robot = robot_.name();
        break;
      case LinkRequest::Command::State:
        break;
      case LinkRequest::Command::MoveJoints: {
        robot_.moveJoints(request.path, request.times);
        // The simulated arm is at the end at once; the reply waits for the move's duration.
        const double wall = (request.times.back() - request.times.front()) * options_.time_scale;
        const auto until = std::chrono::steady_clock::now() +
                           std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(wall));
        while (std::chrono::steady_clock::now() < until && !(stop && stop->load())) {
          std::this_thread::sleep_for(
              std::min<std::chrono::steady_clock::duration>(kPoll, until - std::chrono::steady_clock::now()));
        }
        log("moved through " + std::to_string(request.path.size()) + " waypoints");
        break;
      }
      case LinkRequest::Command::Gripper:
        robot_.setGripper(request.opening);
        break;
      case LinkRequest::Command::AcquireDepth:
        reply.depth = robot_.acquireDepth();
        break;
    }
    reply.ok = true;
    reply.q = robot_.currentJoints();
    reply.opening = robot_.currentOpening();
    reply.holding = robot_.holding();
    return formatLinkReply(reply);
  } catch (const std::exception& e) {
    // DriverError (the robot refused), InputError (bad values): the reply says so.
    reply = LinkReply{};
    reply.id = request.id;
    reply.error = std::string(toString(request.command)) + ": " + e.what();
    log(reply.error);
    return formatLinkReply(reply);
  }
}

void RobotServer::serve(const std::atomic<bool>& stop) {
  while (!stop.load()) {
    std::optional<TcpLine> client;
    try {
      client = listener_->accept(kPoll);
    } catch (const LinkError& e) {
      log(e.what());
      continue;
    }
    if (!client) continue;
    log("client connected");
    try {
      while (!stop.load()) {
        const std::optional<std::string> line = client->readLine(kRobotLinkMaxRequestBytes, kPoll);
        if (!line) continue;
        bool close = false;
        client->writeLine(handle(*line, close, &stop));
        if (close) break;
      }
    } catch (const LinkError& e) {
      // The client went away or sent a line beyond the limit: say why (if it still listens),
      // drop it, wait for the next.
      log(std::string("client dropped: ") + e.what());
      try {
        LinkReply reply;
        reply.error = std::string("connection closed: ") + e.what();
        client->writeLine(formatLinkReply(reply));
      } catch (const LinkError&) {
      }
    }
    client->close();
  }
}

}  // namespace handey
