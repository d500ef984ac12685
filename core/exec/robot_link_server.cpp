#include "core/exec/robot_link_server.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <map>
#include <optional>
#include <vector>

#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/exec/robot_link.hpp"
#include "core/exec/tcp_line.hpp"

namespace handey {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::chrono::milliseconds kPoll{50};
/// The servo's control period: the arm is stepped at 200 Hz while jogged.
constexpr std::chrono::milliseconds kServoPeriod{5};
/// Replies waiting for a client beyond this: it is not reading; it is dropped.
constexpr std::size_t kMaxQueuedReplyBytes = 2 * kRobotLinkMaxReplyBytes;

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

// Compares without an early exit, so the reply time does not tell how much of a guess was right.
bool sameToken(const std::string& a, const std::string& b) {
  unsigned diff = a.size() == b.size() ? 0u : 1u;
  for (std::size_t k = 0; k < a.size(); ++k) {
    diff |= static_cast<unsigned char>(a[k]) ^ static_cast<unsigned char>(k < b.size() ? b[k] : 0);
  }
  return diff == 0;
}

std::string secondsText(double s) { return shortNumber(s) + " s"; }

}  // namespace

namespace {

// The controller's servo (jog) state: the speeds commanded and when, stepped by serve().
struct ServoState {
  Eigen::VectorXd target;
  Clock::time_point last_command{};
  Clock::time_point last_step{};
  bool active = false;
  std::string note;  // why the arm does not follow (the last step's), "" when it does

  bool moving(const RobotDriver& robot) const {
    const Eigen::VectorXd v = robot.servoVelocity();
    return active || (v.size() > 0 && v.cwiseAbs().maxCoeff() > 0.0);
  }
  void command(const Eigen::VectorXd& qdot) {
    const Clock::time_point now = Clock::now();
    if (!active) last_step = now;
    target = qdot;
    last_command = now;
    active = true;
  }
  void stop(const std::string& why) {
    if (!active) return;
    target.setZero();
    note = why;
  }
};

}  // namespace

// One connection of the loop.
struct Session {
  int id = 0;
  int fd = -1;
  std::string peer;
  std::string in;   // received, not yet a whole line
  std::string out;  // replies not yet sent
  Clock::time_point connected, last_request, last_write;
  bool authenticated = false;
  bool closing = false;  // close once `out` is sent
  // A reply held back until `reply_at` (a move's end, a wrong token's delay).
  std::optional<Clock::time_point> reply_at;
  std::string held_reply;
  bool close_after_held = false;
};

struct RobotServer::Impl {
  std::map<int, Session> sessions;  // by id
  int next_id = 1;
  int lease = 0;  // the id of the session holding the arm; 0: free
  ServoState servo;
  std::map<std::string, std::deque<Clock::time_point>> wrong_tokens;  // by address
};

RobotServer::RobotServer(RobotDriver& robot, RobotServerOptions options)
    : robot_(robot), options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  if (const std::string weak = linkTokenProblem(options_.token); !weak.empty()) {
    throw InputError("", "token", weak);
  }
  if (!options_.allow_remote && !isLoopbackHost(options_.host)) {
    throw InputError("", "host",
                     "'" + options_.host +
                         "' is not this machine: listening beyond loopback needs allow_remote");
  }
  const auto nonNegative = [](double v, const char* field) {
    if (!std::isfinite(v) || v < 0) throw InputError("", field, "must be a number >= 0");
  };
  nonNegative(options_.time_scale, "time_scale");
  nonNegative(options_.wrong_token_delay, "wrong_token_delay");
  for (const auto& [v, field] :
       {std::pair<double, const char*>{options_.handshake_timeout, "handshake_timeout"},
        {options_.idle_timeout, "idle_timeout"},
        {options_.write_timeout, "write_timeout"},
        {options_.servo_timeout, "servo_timeout"}}) {
    if (!std::isfinite(v) || v <= 0) throw InputError("", field, "must be a number of seconds > 0");
  }
  if (options_.max_clients < 1) throw InputError("", "max_clients", "must be at least 1");
  if (options_.wrong_tokens_per_minute < 1) {
    throw InputError("", "wrong_tokens_per_minute", "must be at least 1");
  }
  listener_ = std::make_unique<TcpListener>(options_.host, options_.port);
}

RobotServer::~RobotServer() {
  for (auto& [id, s] : impl_->sessions) {
    if (s.fd >= 0) ::close(s.fd);
  }
}

int RobotServer::port() const { return listener_->port(); }

std::size_t RobotServer::clients() const { return impl_->sessions.size(); }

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

namespace {

// What one request line comes to: the reply, whether the connection closes after it, and how
// long the reply is held back.
struct Answer {
  std::string line;
  bool close = false;
  double delay_s = 0.0;
};

// The answer to one request of a session whose token has been checked: `may_take_lease` when
// the arm is free or the session's; a hello, move or gripper command then takes it
// (*takes_lease). `lease_state` is what the reply says otherwise. Shared by handle() and
// serve().
// The reply to a line that does not parse (the session goes on).
std::string malformedReply(const InputError& e,
                           const std::function<void(const std::string&)>& log) {
  LinkReply reply;
  reply.error = std::string("malformed request: ") + e.what();
  log(reply.error);
  return formatLinkReply(reply);
}

std::string errorReply(long long id, const std::string& error) {
  LinkReply reply;
  reply.id = id;
  reply.error = error;
  return formatLinkReply(reply);
}

Answer answer(RobotDriver& robot, const RobotServerOptions& options, const LinkRequest& request,
              bool may_take_lease, bool* takes_lease, const char* lease_state,
              const std::function<void(const std::string&)>& log, ServoState* servo) {
  Answer a;
  LinkReply reply;
  reply.id = request.id;
  const bool moves = request.command == LinkRequest::Command::MoveJoints ||
                     request.command == LinkRequest::Command::Gripper ||
                     request.command == LinkRequest::Command::Servo ||
                     request.command == LinkRequest::Command::Stop;
  const bool wants_lease = moves || request.command == LinkRequest::Command::Hello;
  if (moves && !may_take_lease) {
    reply.error = std::string(
                      "busy: another client holds the arm (the lease); this connection "
                      "may read the state and take depth maps, not ") +
                  toString(request.command);
    log(std::string("refused ") + toString(request.command) + ": the lease is another client's");
    a.line = formatLinkReply(reply);
    return a;
  }
  if (wants_lease && may_take_lease && takes_lease) *takes_lease = true;
  try {
    switch (request.command) {
      case LinkRequest::Command::Hello:
        reply.robot = robot.name();
        break;
      case LinkRequest::Command::State:
        break;
      case LinkRequest::Command::MoveJoints: {
        if (servo != nullptr && servo->moving(robot)) {
          throw DriverError(
              "the arm is being jogged: stop it first (cmd stop, or no servo "
              "command for the servo timeout)");
        }
        robot.moveJoints(request.path, request.times);
        // The simulated arm is at the end at once; the reply waits for the move's duration.
        a.delay_s = (request.times.back() - request.times.front()) * options.time_scale;
        log("moved through " + std::to_string(request.path.size()) + " waypoints");
        break;
      }
      case LinkRequest::Command::Gripper:
        robot.setGripper(request.opening);
        break;
      case LinkRequest::Command::AcquireDepth:
        reply.depth = robot.acquireDepth();
        break;
      case LinkRequest::Command::Servo:
        if (request.qdot.size() != robot.currentJoints().size()) {
          throw InputError("robot link", "qdot",
                           "holds " + std::to_string(request.qdot.size()) +
                               " speeds, the arm has " +
                               std::to_string(robot.currentJoints().size()) + " joints");
        }
        if (robot.servoVelocity().size() == 0) robot.servo(request.qdot, 1e-3);  // refuses
        if (servo != nullptr) servo->command(request.qdot);
        break;
      case LinkRequest::Command::Stop:
        if (servo != nullptr) servo->stop("stopped on request");
        break;
    }
    reply.ok = true;
    reply.q = robot.currentJoints();
    reply.opening = robot.currentOpening();
    reply.holding = robot.holding();
    reply.lease = (wants_lease && may_take_lease) ? "held" : lease_state;
    if (servo != nullptr && (request.command == LinkRequest::Command::Servo ||
                             request.command == LinkRequest::Command::Stop ||
                             request.command == LinkRequest::Command::State)) {
      reply.qdot = robot.servoVelocity();
      reply.servo_note = servo->note;
    }
    a.line = formatLinkReply(reply);
    return a;
  } catch (const std::exception& e) {
    // DriverError (the robot refused), InputError (bad values): the reply says so.
    reply = LinkReply{};
    reply.id = request.id;
    reply.error = std::string(toString(request.command)) + ": " + e.what();
    log(reply.error);
    a.line = formatLinkReply(reply);
    a.delay_s = 0.0;
    return a;
  }
}

}  // namespace

std::string RobotServer::handle(const std::string& line, bool& close) {
  close = false;
  const auto logger = [this](const std::string& m) { log(m); };
  LinkRequest request;
  try {
    request = parseLinkRequest(line);
  } catch (const InputError& e) {
    return malformedReply(e, logger);
  }
  if (!sameToken(request.token, options_.token)) {
    close = true;
    log("refused a request with a wrong token; connection closed");
    return errorReply(request.id, "unauthorized: wrong token");
  }
  return answer(robot_, options_, request, true, nullptr, "held", logger, nullptr).line;
}

void RobotServer::serve(const std::atomic<bool>& stop) {
  Impl& m = *impl_;
  // The servo, stepped in periods of at most kServoPeriod up to `now`: toward the commanded
  // speeds while they are fresh, toward zero once none has come within the servo timeout
  // (the deadman); idle again once the arm has stopped with nothing commanded.
  const auto stepServo = [&](Clock::time_point now) {
    ServoState& v = m.servo;
    if (!v.active) return;
    while (v.last_step < now) {
      const Clock::time_point until = std::min(now, v.last_step + kServoPeriod);
      const double dt = std::chrono::duration<double>(until - v.last_step).count();
      v.last_step = until;
      if (dt <= 0.0) break;
      if (until - v.last_command > seconds(options_.servo_timeout) &&
          v.target.cwiseAbs().maxCoeff() > 0.0) {
        v.target.setZero();
        v.note = "stopped: no servo command within " + secondsText(options_.servo_timeout);
        log(v.note);
      }
      try {
        const ServoStep step = robot_.servo(v.target, dt);
        if (!step.limited.empty())
          v.note = step.limited;
        else if (v.target.cwiseAbs().maxCoeff() > 0.0)
          v.note.clear();
        if (v.target.cwiseAbs().maxCoeff() == 0.0 && step.velocity.cwiseAbs().maxCoeff() == 0.0) {
          v.active = false;
          break;
        }
      } catch (const std::exception& e) {
        v.note = std::string("stopped: ") + e.what();
        v.target.setZero();
        v.active = false;
        log(v.note);
        break;
      }
    }
  };
  const auto logger = [this](const std::string& text) { log(text); };
  const auto drop = [&](Session& s, const std::string& why) {
    log("client " + std::to_string(s.id) + " (" + s.peer + ") dropped: " + why);
    if (s.fd >= 0) ::close(s.fd);
    s.fd = -1;
    if (m.lease == s.id) {
      m.lease = 0;
      m.servo.stop("stopped: the client jogging the arm is gone");
      log("the arm is free (client " + std::to_string(s.id) + " is gone)");
    }
  };
  // Queues a reply; a client whose queue is beyond the limit is not reading: dropped.
  const auto queue = [&](Session& s, const std::string& reply_line) {
    if (s.out.empty()) s.last_write = Clock::now();
    s.out += reply_line;
    s.out += '\n';
    if (s.out.size() > kMaxQueuedReplyBytes) drop(s, "it does not read its replies");
  };
  const auto leaseState = [&](const Session& s) {
    return m.lease == 0 ? "free" : m.lease == s.id ? "held" : "taken";
  };
  // Wrong tokens from `peer` in the last minute (older ones forgotten).
  const auto recentWrong = [&](const std::string& peer, Clock::time_point now) -> std::size_t {
    auto it = m.wrong_tokens.find(peer);
    if (it == m.wrong_tokens.end()) return 0;
    while (!it->second.empty() && now - it->second.front() > std::chrono::minutes(1)) {
      it->second.pop_front();
    }
    if (it->second.empty()) {
      m.wrong_tokens.erase(it);
      return 0;
    }
    return it->second.size();
  };

  // One line of a session: the token, the lease, the answer.
  // A wrong token's reply, held back for the delay, then the connection closed.
  const auto refuseLater = [&](Session& s, const std::string& reply, Clock::time_point now) {
    s.held_reply = reply;
    s.reply_at = now + seconds(options_.wrong_token_delay);
    s.close_after_held = true;
  };
  const auto process = [&](Session& s, const std::string& line, Clock::time_point now) {
    s.last_request = now;
    LinkRequest request;
    try {
      request = parseLinkRequest(line);
    } catch (const InputError& e) {
      queue(s, malformedReply(e, logger));
      return;
    }
    if (!s.authenticated) {
      if (recentWrong(s.peer, now) >= static_cast<std::size_t>(options_.wrong_tokens_per_minute)) {
        log("refused a token from " + s.peer + " uncompared: too many wrong tokens");
        refuseLater(s,
                    errorReply(request.id, "unauthorized: too many wrong tokens from " + s.peer +
                                               " in the last minute; tokens from it are not "
                                               "compared until it has passed"),
                    now);
        return;
      }
      if (!sameToken(request.token, options_.token)) {
        m.wrong_tokens[s.peer].push_back(now);
        log("refused a request with a wrong token from " + s.peer + "; connection closed");
        refuseLater(s, errorReply(request.id, "unauthorized: wrong token"), now);
        return;
      }
      s.authenticated = true;
    } else if (!sameToken(request.token, options_.token)) {
      // A session that showed the right token before and now another: closed at once.
      log("refused a request with a wrong token; connection closed");
      queue(s, errorReply(request.id, "unauthorized: wrong token"));
      s.closing = true;
      return;
    }
    bool takes = false;
    const bool may = m.lease == 0 || m.lease == s.id;
    const Answer a =
        answer(robot_, options_, request, may, &takes, leaseState(s), logger, &m.servo);
    if (takes && m.lease != s.id) {
      m.lease = s.id;
      log("client " + std::to_string(s.id) + " holds the arm");
    }
    if (a.delay_s > 0.0) {
      s.held_reply = a.line;
      s.reply_at = now + seconds(a.delay_s);
      s.close_after_held = a.close;
    } else {
      queue(s, a.line);
      if (a.close) s.closing = true;
    }
  };

  std::vector<pollfd> fds;
  std::vector<int> ids;
  while (!stop.load()) {
    fds.clear();
    ids.clear();
    fds.push_back(pollfd{listener_->fd(), POLLIN, 0});
    ids.push_back(0);
    for (auto& [id, s] : m.sessions) {
      short events = 0;
      // Requests are read only while nothing waits to be sent or held back: a client's
      // requests are answered in order, and a flood of them stays in its own socket.
      if (!s.closing && !s.reply_at && s.out.empty()) events |= POLLIN;
      if (!s.out.empty()) events |= POLLOUT;
      fds.push_back(pollfd{s.fd, events, 0});
      ids.push_back(id);
    }
    // While the arm is jogged the loop turns at the servo period, not the poll period.
    const int wait_ms =
        m.servo.active ? static_cast<int>(kServoPeriod.count()) : static_cast<int>(kPoll.count());
    const int ready = ::poll(fds.data(), fds.size(), wait_ms);
    if (ready < 0 && errno != EINTR) {
      log(std::string("poll failed: ") + std::strerror(errno));
      break;
    }
    if (stop.load()) break;
    Clock::time_point now = Clock::now();
    stepServo(now);

    // New connections.
    if (ready > 0 && (fds[0].revents & POLLIN)) {
      for (int k = 0; k < 64; ++k) {
        std::string peer;
        int fd = -1;
        try {
          fd = listener_->acceptWaiting(&peer);
        } catch (const LinkError& e) {
          log(e.what());
          break;
        }
        if (fd < 0) break;
        if (m.sessions.size() >= static_cast<std::size_t>(options_.max_clients)) {
          LinkReply reply;
          reply.error = "busy: " + std::to_string(options_.max_clients) +
                        " connections are open, the most this controller serves";
          const std::string text = formatLinkReply(reply) + "\n";
          (void)!::send(fd, text.data(), text.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
          ::close(fd);
          log("refused a connection from " + peer + ": " + std::to_string(options_.max_clients) +
              " open");
          continue;
        }
        Session s;
        s.id = m.next_id++;
        s.fd = fd;
        s.peer = peer;
        s.connected = s.last_request = s.last_write = now;
        log("client " + std::to_string(s.id) + " connected from " + peer);
        m.sessions.emplace(s.id, std::move(s));
      }
    }

    // Reads and writes.
    for (size_t k = 1; k < fds.size(); ++k) {
      auto it = m.sessions.find(ids[k]);
      if (it == m.sessions.end()) continue;
      Session& s = it->second;
      const short rev = fds[k].revents;
      if (s.fd < 0 || rev == 0) continue;
      if (rev & POLLNVAL) {
        drop(s, "its socket is not valid");
        continue;
      }
      if (rev & POLLOUT) {
        while (!s.out.empty()) {
          const ssize_t n = ::send(s.fd, s.out.data(), s.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
          if (n > 0) {
            s.out.erase(0, static_cast<std::size_t>(n));
            s.last_write = now;
            continue;
          }
          if (n < 0 && errno == EINTR) continue;
          if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
          drop(s, std::string("the connection was lost while sending: ") + std::strerror(errno));
          break;
        }
        if (s.fd < 0) continue;
      }
      if (!(fds[k].events & POLLIN)) {
        // Not reading it now: a connection that is gone is dropped, its data left unread.
        if (rev & (POLLHUP | POLLERR)) drop(s, "the connection was lost");
        continue;
      }
      if (rev & (POLLIN | POLLHUP | POLLERR)) {
        char chunk[65536];
        const ssize_t n = ::recv(s.fd, chunk, sizeof chunk, MSG_DONTWAIT);
        if (n == 0) {
          drop(s, "it closed the connection");
          continue;
        }
        if (n < 0) {
          if (errno != EINTR && errno != EAGAIN && errno != EWOULDBLOCK) {
            drop(s, std::string("the connection was lost: ") + std::strerror(errno));
          }
          continue;
        }
        s.in.append(chunk, static_cast<std::size_t>(n));
      }
    }

    // Whole lines, one per session at a time (the next once its reply is on its way).
    now = Clock::now();
    for (auto& [id, s] : m.sessions) {
      if (s.fd < 0 || s.closing) continue;
      while (!s.reply_at && s.out.empty() && !s.closing && s.fd >= 0) {
        const std::size_t nl = s.in.find('\n');
        if (nl == std::string::npos) {
          if (s.in.size() > kRobotLinkMaxRequestBytes) {
            LinkReply reply;
            reply.error = "connection closed: a line longer than the limit of " +
                          std::to_string(kRobotLinkMaxRequestBytes) + " bytes";
            queue(s, formatLinkReply(reply));
            s.closing = true;
            s.in.clear();
            log("client " + std::to_string(id) + ": a request line beyond the limit; closing");
          }
          break;
        }
        std::string line = s.in.substr(0, nl);
        s.in.erase(0, nl + 1);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.size() > kRobotLinkMaxRequestBytes) {
          LinkReply reply;
          reply.error = "connection closed: a line of " + std::to_string(line.size()) +
                        " bytes is longer than the limit of " +
                        std::to_string(kRobotLinkMaxRequestBytes);
          queue(s, formatLinkReply(reply));
          s.closing = true;
          break;
        }
        process(s, line, now);
      }
    }

    // Held replies whose time has come; timeouts; closes.
    now = Clock::now();
    for (auto it = m.sessions.begin(); it != m.sessions.end();) {
      Session& s = it->second;
      if (s.fd >= 0 && s.reply_at && now >= *s.reply_at) {
        s.reply_at.reset();
        s.last_request = now;
        queue(s, s.held_reply);
        s.held_reply.clear();
        if (s.close_after_held) s.closing = true;
      }
      if (s.fd >= 0 && !s.out.empty() && now - s.last_write > seconds(options_.write_timeout)) {
        drop(s, "it took none of its reply for " + secondsText(options_.write_timeout) +
                    " (a client that does not read)");
      }
      if (s.fd >= 0 && !s.authenticated && !s.reply_at &&
          now - s.connected > seconds(options_.handshake_timeout)) {
        drop(s,
             "no request with the right token within " + secondsText(options_.handshake_timeout));
      }
      if (s.fd >= 0 && s.authenticated && !s.reply_at && s.out.empty() &&
          now - s.last_request > seconds(options_.idle_timeout)) {
        drop(s, "idle for " + secondsText(options_.idle_timeout));
      }
      if (s.fd >= 0 && s.closing && s.out.empty() && !s.reply_at) {
        ::shutdown(s.fd, SHUT_WR);
        drop(s, "closed by the controller");
      }
      if (s.fd < 0) {
        it = m.sessions.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (auto& [id, s] : m.sessions) {
    if (s.fd >= 0) ::close(s.fd);
  }
  m.sessions.clear();
  m.lease = 0;
}

}  // namespace handey
