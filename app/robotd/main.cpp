// handey-robotd: a robot-controller simulator that serves the robot link (core/exec/
// robot_link.hpp) with its own world model (a SimulatedRobot of the scene), so the workstation
// can be run and tested against a separate process as against a real cell's controller.
//
//   handey-robotd --scene S [--port P] [--host H] [--allow-remote] [--time-scale X] [--seed N]
//                 [--token-file F]   (else the environment's HANDEY_ROBOT_TOKEN)
//                 [--handshake-timeout s] [--idle-timeout s] [--write-timeout s]
//                 [--max-clients N] [--wrong-token-delay s] [--servo-timeout s]
//   handey-robotd --new-token F      writes a new random token into F (mode 0600), prints F
//
// Prints one JSON line on standard output once it listens ({"listening", "port", "robot"}),
// then its log on standard error. Stops on SIGINT or SIGTERM (within 50 ms, whatever the
// clients do). Exit 2 for bad input; a token on the command line (--token) is refused: every
// user of the machine can read it in the process list.

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "core/common/error.hpp"
#include "core/exec/robot_link.hpp"
#include "core/exec/robot_link_server.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/exec/tcp_line.hpp"
#include "core/world/scene_file.hpp"

namespace {

std::atomic<bool> g_stop{false};

void onSignal(int) { g_stop.store(true); }

void usage(std::ostream& out) {
  out << "usage: handey-robotd --scene S [--port P (default 30100, 0: any)] [--host H]\n"
         "                     [--allow-remote] [--time-scale X (default 1)] [--seed N]\n"
         "                     [--token-file F (mode 0600)] (else $HANDEY_ROBOT_TOKEN)\n"
         "                     [--handshake-timeout s (5)] [--idle-timeout s (600)]\n"
         "                     [--write-timeout s (5)] [--max-clients N (128)]\n"
         "                     [--wrong-token-delay s (1)] [--servo-timeout s (0.1)]\n"
         "       handey-robotd --new-token F   (a new 256-bit token in F, mode 0600)\n";
}

double numberOf(const std::map<std::string, std::string>& options, const std::string& key,
                double fallback) {
  const auto it = options.find(key);
  if (it == options.end()) return fallback;
  std::istringstream in(it->second);
  double v = 0;
  if (!(in >> v) || !in.eof()) {
    throw handey::InputError("", "--" + key, "'" + it->second + "' is not a number");
  }
  return v;
}

// --new-token F: a new token into a file that did not exist, the owner's alone.
int writeNewToken(const std::string& path) {
  const std::string token = handey::newLinkToken();
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    throw handey::InputError(
        path, "--new-token",
        std::string("cannot create it (it must not exist yet): ") + std::strerror(errno));
  }
  const std::string line = token + "\n";
  const bool written = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  const bool closed = ::close(fd) == 0;
  if (!written || !closed) {
    ::unlink(path.c_str());
    throw handey::InputError(path, "--new-token", "could not be written");
  }
  std::cout << "{\"token_file\": \"" << path << "\"}" << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::set<std::string> keys = {"scene",
                                      "port",
                                      "host",
                                      "time-scale",
                                      "seed",
                                      "token",
                                      "token-file",
                                      "new-token",
                                      "handshake-timeout",
                                      "idle-timeout",
                                      "write-timeout",
                                      "max-clients",
                                      "wrong-token-delay",
                                      "servo-timeout"};
  std::map<std::string, std::string> options;
  bool allow_remote = false;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string word = argv[i];
      if (word == "--help" || word == "-h") {
        usage(std::cout);
        return 0;
      }
      if (word == "--allow-remote") {
        allow_remote = true;
        continue;
      }
      if (word.rfind("--", 0) != 0 || !keys.count(word.substr(2))) {
        throw handey::InputError("", word, "unknown option (see handey-robotd --help)");
      }
      if (i + 1 >= argc) throw handey::InputError("", word, "needs a value");
      options[word.substr(2)] = argv[++i];
    }
    if (options.count("token")) {
      throw handey::InputError("", "--token",
                               "a token on the command line is visible to every user of the "
                               "machine (ps): give it in a file of mode 0600 (--token-file F) "
                               "or in $HANDEY_ROBOT_TOKEN");
    }
    if (options.count("new-token")) return writeNewToken(options["new-token"]);
    if (!options.count("scene"))
      throw handey::InputError("", "--scene", "required option is missing");
    std::string token;
    if (options.count("token-file")) {
      token = handey::readLinkToken(options["token-file"]);
    } else if (const char* env = std::getenv("HANDEY_ROBOT_TOKEN")) {
      token = env;
    }
    handey::SimulatedRobotOptions sim;
    sim.range.seed =
        static_cast<std::uint64_t>(numberOf(options, "seed", static_cast<double>(sim.range.seed)));
    handey::SimulatedRobot robot(handey::loadScene(options["scene"]), sim);
    handey::RobotServerOptions server_options;
    server_options.host = options.count("host") ? options["host"] : "127.0.0.1";
    server_options.port =
        static_cast<int>(numberOf(options, "port", handey::kRobotLinkDefaultPort));
    server_options.token = token;
    server_options.allow_remote = allow_remote;
    server_options.time_scale = numberOf(options, "time-scale", 1.0);
    server_options.handshake_timeout =
        numberOf(options, "handshake-timeout", server_options.handshake_timeout);
    server_options.idle_timeout = numberOf(options, "idle-timeout", server_options.idle_timeout);
    server_options.write_timeout = numberOf(options, "write-timeout", server_options.write_timeout);
    server_options.wrong_token_delay =
        numberOf(options, "wrong-token-delay", server_options.wrong_token_delay);
    server_options.servo_timeout = numberOf(options, "servo-timeout", server_options.servo_timeout);
    const double max_clients = numberOf(options, "max-clients", server_options.max_clients);
    if (!(max_clients >= 1 && max_clients <= 1000) || max_clients != std::floor(max_clients)) {
      throw handey::InputError("", "--max-clients", "must be a whole number from 1 to 1000");
    }
    server_options.max_clients = static_cast<int>(max_clients);
    server_options.log = [](const std::string& line) {
      std::cerr << "handey-robotd: " << line << "\n";
    };
    handey::RobotServer server(robot, server_options);
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    std::cout << "{\"listening\": \"" << server_options.host << "\", \"port\": " << server.port()
              << ", \"robot\": \"" << robot.name() << "\"}" << std::endl;
    server.serve(g_stop);
    std::cerr << "handey-robotd: stopped\n";
    return 0;
  } catch (const handey::InputError& e) {
    std::cerr << "handey-robotd: " << e.what() << "\n";
    return 2;
  } catch (const handey::LinkError& e) {
    std::cerr << "handey-robotd: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "handey-robotd: internal error: " << e.what() << "\n";
    return 2;
  }
}
