// Regressions found by fuzzing the robot link's parsers (tests/fuzz, README "Fuzzing"): each
// input is the one the fuzzer found (or its essence), inline.

#include <gtest/gtest.h>

#include <string>

#include "core/common/error.hpp"
#include "core/exec/robot_link.hpp"
#include "core/exec/robot_link_server.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// True when every byte belongs to a well-formed UTF-8 sequence (what JSON text must hold).
bool isUtf8(const std::string& s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    const std::size_t n = c < 0x80         ? 1
                          : (c >> 5) == 6  ? 2
                          : (c >> 4) == 14 ? 3
                          : (c >> 3) == 30 ? 4
                                           : 0;
    if (n == 0 || i + n > s.size()) return false;
    for (std::size_t k = 1; k < n; ++k) {
      if ((static_cast<unsigned char>(s[i + k]) & 0xC0) != 0x80) return false;
    }
    i += n;
  }
  return true;
}

std::string parseError(const std::string& line) {
  try {
    parseLinkRequest(line);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "parseLinkRequest accepted " << line;
  return "";
}

// fuzz_link_request: a byte that is not UTF-8 where the parser stops. nlohmann's message
// quotes it raw; the controller put the message into its error reply, whose JSON writer threw
// (type_error 316), so RobotServer::handle, documented never to throw, threw and the serving
// thread ended.
const std::string kBadByteRequest =
    "{\"id\":1,\"token\"\xba\"secret-token-7Hq2Lm9Zx\",\"cmd\":\"hello\"}";

TEST(RobotLinkFuzzRegression, AParseErrorAtABadByteIsValidUtf8) {
  const std::string message = parseError(kBadByteRequest);
  EXPECT_NE(message.find("malformed JSON"), std::string::npos) << message;
  EXPECT_TRUE(isUtf8(message)) << message;
}

TEST(RobotLinkFuzzRegression, AnErrorReplyWithBytesThatAreNotUtf8IsStillWritten) {
  LinkReply reply;
  reply.id = 7;
  reply.error = "malformed request: \xba\xff end";
  std::string line;
  ASSERT_NO_THROW(line = formatLinkReply(reply));
  const LinkReply back = parseLinkReply(line);
  EXPECT_FALSE(back.ok);
  EXPECT_EQ(back.id, 7);
  EXPECT_NE(back.error.find("malformed request: "), std::string::npos);
  EXPECT_NE(back.error.find(" end"), std::string::npos);
}

TEST(RobotLinkFuzzRegression, TheControllerAnswersARequestWithABadByte) {
  SimulatedRobot robot(loadScene(test::modelPath("scenes/figure1.scene.json")));
  RobotServerOptions options;
  options.port = 0;
  options.token = "secret-token-7Hq2Lm9Zx";
  RobotServer server(robot, options);
  bool close = false;
  std::string line;
  ASSERT_NO_THROW(line = server.handle(kBadByteRequest, close));
  const LinkReply reply = parseLinkReply(line);
  EXPECT_FALSE(reply.ok);
  EXPECT_NE(reply.error.find("malformed request"), std::string::npos) << reply.error;
  EXPECT_FALSE(close);
}

// A long value quoted in a message is cut to 60 bytes; the cut fell inside a multi-byte
// character and left half of it, so the message was not valid UTF-8 either.
TEST(RobotLinkFuzzRegression, AQuotedValueIsCutBetweenCharacters) {
  std::string euros;
  for (int i = 0; i < 30; ++i) euros += "\xe2\x82\xac";  // U+20AC, 3 bytes each
  const std::string message = parseError(
      "{\"id\":2,\"token\":\"secret-token-7Hq2Lm9Zx\",\"cmd\":\"gripper\",\"opening\":\"" + euros +
      "\"}");
  EXPECT_NE(message.find("opening"), std::string::npos) << message;
  EXPECT_NE(message.find("..."), std::string::npos) << message;
  EXPECT_TRUE(isUtf8(message)) << message;
}

}  // namespace
}  // namespace handey
