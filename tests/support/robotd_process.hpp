#pragma once
// A handey-robotd child process for the robot-link tests: started on the bundled Figure-1
// workcell on a free port (read from its first output line), stopped (SIGTERM) when destroyed,
// or killed at will to play a controller that dies.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "tests/support/test_support.hpp"

extern char** environ;

namespace handey::test {

class Robotd {
 public:
  /// `quiet`: its log (standard error) goes to /dev/null (tests that open many connections).
  Robotd(const std::string& token, const std::vector<std::string>& extra, bool quiet = false) {
    int out[2];
    if (pipe(out) != 0) return;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], 1);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    if (quiet) posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    std::vector<std::string> words = {HANDEY_ROBOTD_PATH, "--scene",
                                      test::modelPath("scenes/figure1.scene.json"), "--port", "0"};
    words.insert(words.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (std::string& w : words) argv.push_back(w.data());
    argv.push_back(nullptr);
    // The token in the environment, as a cell would give it (never on the command line).
    std::vector<std::string> env_words;
    for (char** e = environ; *e != nullptr; ++e) {
      if (std::string(*e).rfind("HANDEY_ROBOT_TOKEN=", 0) != 0) env_words.emplace_back(*e);
    }
    env_words.push_back("HANDEY_ROBOT_TOKEN=" + token);
    std::vector<char*> envp;
    for (std::string& w : env_words) envp.push_back(w.data());
    envp.push_back(nullptr);
    if (posix_spawn(&pid_, HANDEY_ROBOTD_PATH, &actions, nullptr, argv.data(), envp.data()) != 0) {
      pid_ = -1;
    }
    posix_spawn_file_actions_destroy(&actions);
    close(out[1]);
    FILE* in = fdopen(out[0], "r");
    char line[512] = {0};
    if (in && fgets(line, sizeof line, in)) {
      const std::string text = line;
      const auto at = text.find("\"port\": ");
      if (at != std::string::npos) port_ = std::stoi(text.substr(at + 8));
    }
    if (in) fclose(in);
  }
  ~Robotd() { kill(SIGTERM); }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  /// The caller has waited for the process itself: nothing to stop any more.
  void reaped() { pid_ = -1; }
  void kill(int sig) {
    if (pid_ > 0) {
      ::kill(pid_, sig);
      int status = 0;
      waitpid(pid_, &status, 0);
      pid_ = -1;
    }
  }

 private:
  pid_t pid_ = -1;
  int port_ = 0;
};

}  // namespace handey::test
