// The robot link under attack, against a real handey-robotd on
// loopback: idle, slow and flooding connections do not keep a legitimate client out; one
// client holds the arm at a time; SIGTERM stops the server whatever the clients do; wrong
// tokens are delayed and rate limited; weak tokens and tokens on the command line are refused.
// Counts and times are bounded (a few hundred connections, seconds of waiting); the times
// printed are measurements, the bounds asserted are hang guards far above them.

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "core/common/error.hpp"
#include "core/exec/network_robot.hpp"
#include "core/exec/robot_link.hpp"
#include "tests/support/robotd_process.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
constexpr const char* kToken = "attack-test-token-R7q2Zx9Lm4Wp";

double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// A raw loopback connection (no line discipline): what an attacker has.
class Raw {
 public:
  explicit Raw(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  ~Raw() {
    if (fd_ >= 0) ::close(fd_);
  }
  Raw(const Raw&) = delete;
  Raw& operator=(const Raw&) = delete;
  Raw(Raw&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }

  bool open() const { return fd_ >= 0; }
  // Sends what the socket takes now (never blocks); the bytes taken.
  size_t sendSome(const std::string& data) {
    const ssize_t n = ::send(fd_, data.data(), data.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    return n > 0 ? static_cast<size_t>(n) : 0;
  }
  void sendLine(const std::string& line) {
    const std::string data = line + "\n";
    ASSERT_EQ(::send(fd_, data.data(), data.size(), MSG_NOSIGNAL),
              static_cast<ssize_t>(data.size()));
  }
  // One line within `timeout` ("" on timeout or close).
  std::string readLine(std::chrono::milliseconds timeout) {
    const auto until = Clock::now() + timeout;
    for (;;) {
      const size_t nl = buffer_.find('\n');
      if (nl != std::string::npos) {
        std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        return line;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
      if (left.count() <= 0) return "";
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return "";
      char chunk[4096];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n <= 0) return "";
      buffer_.append(chunk, static_cast<size_t>(n));
    }
  }
  // Whether the server closed the connection within `timeout` (reading and discarding).
  bool closedWithin(std::chrono::milliseconds timeout) {
    const auto until = Clock::now() + timeout;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
      if (left.count() <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
      char chunk[65536];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n <= 0) return true;
    }
  }

 private:
  int fd_ = -1;
  std::string buffer_;
};

std::string request(long long id, const std::string& token, const std::string& cmd,
                    const std::string& extra = "") {
  return "{\"id\": " + std::to_string(id) + ", \"token\": \"" + token + "\", \"cmd\": \"" + cmd +
         "\"" + extra + "}";
}

NetworkRobotOptions clientOptions(int port) {
  NetworkRobotOptions o;
  o.host = "127.0.0.1";
  o.port = port;
  o.token = kToken;
  return o;
}

TEST(RobotLinkAttack, ALegitimateClientIsServedWhile50Idle50SlowAnd1FloodingConnectionsAreOpen) {
  test::Robotd robotd(
      kToken, {"--time-scale", "0", "--handshake-timeout", "3", "--write-timeout", "1"}, true);
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  std::vector<Raw> idle, slow;
  for (int k = 0; k < 50; ++k) idle.emplace_back(robotd.port());
  for (int k = 0; k < 50; ++k) {
    slow.emplace_back(robotd.port());
    // Half a request, the rest never comes (a byte now and then would not help it: the
    // handshake timeout counts from the connection).
    slow.back().sendSome("{\"id\": 1, \"tok");
  }
  // The flooder, with the right token: requests as fast as the socket takes them, never a
  // reply read (the replies pile up on the controller's side until it gives up on it).
  Raw flood(robotd.port());
  ASSERT_TRUE(flood.open());
  std::string lines;
  for (int k = 0; k < 2000; ++k) lines += request(k, kToken, "state") + "\n";
  size_t flooded = 0;
  for (int round = 0; round < 20; ++round) flooded += flood.sendSome(lines);
  for (const Raw& r : idle) ASSERT_TRUE(r.open());
  for (const Raw& r : slow) ASSERT_TRUE(r.open());

  const auto t0 = Clock::now();
  NetworkRobot robot(clientOptions(robotd.port()));  // throws DriverError if not served
  const Eigen::VectorXd q = robot.currentJoints();
  robot.setGripper(0.05);
  const double served = secondsSince(t0);
  EXPECT_EQ(q.size(), 6);
  EXPECT_NEAR(robot.currentOpening(), 0.05, 1e-9);
  std::printf(
      "[ measured ] a legitimate hello, state and gripper served in %.3f s with 101 "
      "hostile connections open (%zu bytes flooded)\n",
      served, flooded);
  EXPECT_LT(served, 10.0) << "hang guard";

  // The idle and slow ones are dropped after the handshake timeout, the flooder once it
  // stops taking replies; the legitimate client stays.
  for (Raw& r : idle) EXPECT_TRUE(r.closedWithin(10s)) << "an idle connection was kept";
  for (Raw& r : slow) EXPECT_TRUE(r.closedWithin(10s)) << "a slow connection was kept";
  EXPECT_TRUE(flood.closedWithin(10s)) << "the flooder was kept";
  EXPECT_NO_THROW(robot.setGripper(0.04));
}

TEST(RobotLinkAttack, OneClientHoldsTheArmAndTheOthersAreToldSo) {
  test::Robotd robotd(kToken, {"--time-scale", "0"}, true);
  ASSERT_GT(robotd.port(), 0);
  auto first = std::make_unique<NetworkRobot>(clientOptions(robotd.port()));
  // A second workstation is refused with the reason, not queued behind the first.
  try {
    NetworkRobot second(clientOptions(robotd.port()));
    ADD_FAILURE() << "a second client got the arm";
  } catch (const DriverError& e) {
    EXPECT_NE(std::string(e.what()).find("another client holds the arm"), std::string::npos)
        << e.what();
  }
  // A raw one may read the state, not move.
  Raw watcher(robotd.port());
  watcher.sendLine(request(1, kToken, "hello"));
  const LinkReply hello = parseLinkReply(watcher.readLine(5s));
  EXPECT_TRUE(hello.ok);
  EXPECT_EQ(hello.lease, "taken");
  watcher.sendLine(request(2, kToken, "state"));
  EXPECT_TRUE(parseLinkReply(watcher.readLine(5s)).ok);
  watcher.sendLine(request(3, kToken, "gripper", ", \"opening\": 0.02"));
  const LinkReply refused = parseLinkReply(watcher.readLine(5s));
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.error.find("busy: another client holds the arm"), std::string::npos)
      << refused.error;
  first->setGripper(0.03);
  // Once the holder has gone, the next one gets it.
  first.reset();
  std::this_thread::sleep_for(200ms);
  NetworkRobot next(clientOptions(robotd.port()));
  EXPECT_NO_THROW(next.setGripper(0.05));
}

TEST(RobotLinkAttack, SigtermStopsTheServerWhateverTheClientsDo) {
  auto robotd =
      std::make_unique<test::Robotd>(kToken, std::vector<std::string>{"--time-scale", "1"}, true);
  ASSERT_GT(robotd->port(), 0);
  // A client in the middle of a 60 s move, a flooder, an idle one.
  Raw mover(robotd->port());
  mover.sendLine(request(1, kToken, "hello"));
  ASSERT_FALSE(mover.readLine(5s).empty());
  mover.sendLine(request(2, kToken, "move_joints",
                         ", \"path\": [[0,-0.785,-1.5708,0,0,0],[0.1,-0.7,-1.5,0,0.2,0]], "
                         "\"times\": [0, 60]"));
  Raw flood(robotd->port());
  std::string lines;
  for (int k = 0; k < 2000; ++k) lines += "not json at all, again and again\n";
  for (int round = 0; round < 20; ++round) flood.sendSome(lines);
  Raw idle(robotd->port());
  std::this_thread::sleep_for(100ms);
  const pid_t pid = robotd->pid();
  const auto t0 = Clock::now();
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  int status = 0;
  bool exited = false;
  while (secondsSince(t0) < 10.0) {
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      break;
    }
    std::this_thread::sleep_for(5ms);
  }
  const double took = secondsSince(t0);
  if (!exited) ::kill(pid, SIGKILL), ::waitpid(pid, &status, 0);
  ASSERT_TRUE(exited) << "handey-robotd did not stop within 10 s of SIGTERM";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  std::printf("[ measured ] handey-robotd stopped %.3f s after SIGTERM\n", took);
  robotd->reaped();
}

TEST(RobotLinkAttack, WrongTokensAreDelayedThenRateLimitedPerAddress) {
  test::Robotd robotd(kToken, {"--time-scale", "0", "--wrong-token-delay", "0.05"}, true);
  ASSERT_GT(robotd.port(), 0);
  // A session that showed the right token before the guessing goes on through it.
  Raw legit(robotd.port());
  legit.sendLine(request(1, kToken, "state"));
  ASSERT_TRUE(parseLinkReply(legit.readLine(5s)).ok);
  int wrong = 0, limited = 0;
  for (int k = 0; k < 24; ++k) {
    Raw guess(robotd.port());
    const auto t0 = Clock::now();
    guess.sendLine(
        request(k, "guess-number-" + std::to_string(100000 + k) + "-abcdefghij", "state"));
    const std::string line = guess.readLine(5s);
    const double waited = secondsSince(t0);
    ASSERT_FALSE(line.empty()) << "no reply to guess " << k;
    const LinkReply reply = parseLinkReply(line);
    EXPECT_FALSE(reply.ok);
    EXPECT_GE(waited, 0.04) << "a wrong token answered without the delay";
    wrong += reply.error == "unauthorized: wrong token" ? 1 : 0;
    limited += reply.error.find("too many wrong tokens") != std::string::npos ? 1 : 0;
    EXPECT_TRUE(guess.closedWithin(5s));
  }
  EXPECT_EQ(wrong, 20) << "the default limit is 20 wrong tokens a minute per address";
  EXPECT_EQ(limited, 4);
  // Meanwhile even the right token is not compared from this address...
  Raw late(robotd.port());
  late.sendLine(request(99, kToken, "state"));
  const LinkReply uncompared = parseLinkReply(late.readLine(5s));
  EXPECT_FALSE(uncompared.ok);
  EXPECT_NE(uncompared.error.find("too many wrong tokens"), std::string::npos) << uncompared.error;
  // ... but the session that had shown it is served.
  legit.sendLine(request(2, kToken, "state"));
  EXPECT_TRUE(parseLinkReply(legit.readLine(5s)).ok);
}

TEST(RobotLinkAttack, TheConnectionsBeyondTheLimitAreToldAndClosed) {
  test::Robotd robotd(kToken, {"--time-scale", "0", "--max-clients", "3"}, true);
  ASSERT_GT(robotd.port(), 0);
  std::vector<Raw> three;
  for (int k = 0; k < 3; ++k) three.emplace_back(robotd.port());
  std::this_thread::sleep_for(200ms);
  Raw fourth(robotd.port());
  const std::string line = fourth.readLine(5s);
  ASSERT_FALSE(line.empty());
  const LinkReply reply = parseLinkReply(line);
  EXPECT_FALSE(reply.ok);
  EXPECT_NE(reply.error.find("busy: 3 connections are open"), std::string::npos) << reply.error;
  EXPECT_TRUE(fourth.closedWithin(5s));
}

// handey-robotd with `args` and the token in the environment: its exit code and standard
// error.
std::pair<int, std::string> runRobotd(const std::string& args, const std::string& env_token) {
  const std::string err = test::tempDir() + "/robotd_attack.err";
  const std::string command = "HANDEY_ROBOT_TOKEN='" + env_token + "' timeout 20 '" +
                              std::string(HANDEY_ROBOTD_PATH) + "' " + args + " > /dev/null 2> '" +
                              err + "'";
  const int status = std::system(command.c_str());
  std::ifstream in(err);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, text};
}

TEST(RobotLinkAttack, WeakTokensAndTokensOnTheCommandLineAreRefused) {
  const std::string scene = test::modelPath("scenes/figure1.scene.json");
  auto [code, err] = runRobotd("--scene '" + scene + "' --port 0 --token " + kToken, "");
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find("--token"), std::string::npos) << err;
  EXPECT_NE(err.find("visible to every user"), std::string::npos) << err;
  std::tie(code, err) = runRobotd("--scene '" + scene + "' --port 0", "password123");
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find("token"), std::string::npos) << err;
  EXPECT_NE(err.find("fewer than the 128"), std::string::npos) << err;
  EXPECT_FALSE(linkTokenProblem("password123").empty());
  EXPECT_FALSE(linkTokenProblem(std::string(40, 'a')).empty()) << "8 distinct characters needed";
  EXPECT_TRUE(linkTokenProblem(kToken).empty()) << linkTokenProblem(kToken);
  const std::string fresh = newLinkToken();
  EXPECT_EQ(fresh.size(), 43u);
  EXPECT_TRUE(linkTokenProblem(fresh).empty()) << linkTokenProblem(fresh);
  EXPECT_NE(fresh, newLinkToken());
}

TEST(RobotLinkAttack, NewTokenWritesAFileOnlyItsOwnerCanReadAndNeverOverwrites) {
  const std::string path = test::tempDir() + "/robotd_new.token";
  std::remove(path.c_str());
  auto [code, err] = runRobotd("--new-token '" + path + "'", "");
  ASSERT_EQ(code, 0) << err;
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  const std::string token = readLinkToken(path);
  EXPECT_TRUE(linkTokenProblem(token).empty());
  std::tie(code, err) = runRobotd("--new-token '" + path + "'", "");
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find("must not exist yet"), std::string::npos) << err;
  EXPECT_EQ(readLinkToken(path), token) << "the token file was overwritten";
}

}  // namespace
}  // namespace handey
