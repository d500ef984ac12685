// Fuzz target: the robot link's request parser (parseLinkRequest), as the controller uses it:
// a request that parses must format and parse back; one that does not gets an error reply
// carrying the parser's message (RobotServer::handle), which must format and parse too.

#include <string>

#include "core/exec/robot_link.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  const std::string line = fuzz::asText(data, size);
  LinkRequest request;
  std::string error;
  try {
    request = parseLinkRequest(line);
  } catch (const InputError& e) {
    error = e.what();
  } catch (const std::exception& e) {
    fuzz::fail("parseLinkRequest", std::string("undocumented exception: ") + e.what());
  }
  if (error.empty()) {
    std::string written;
    fuzz::mustSucceed("formatLinkRequest of a request that was read",
                      [&] { written = formatLinkRequest(request); });
    fuzz::mustSucceed("parseLinkRequest of what formatLinkRequest wrote",
                      [&] { parseLinkRequest(written); });
    return 0;
  }
  LinkReply reply;
  reply.error = "malformed request: " + error;
  std::string written;
  fuzz::mustSucceed("formatLinkReply of the error reply",
                    [&] { written = formatLinkReply(reply); });
  fuzz::mustSucceed("parseLinkReply of the error reply", [&] { parseLinkReply(written); });
  return 0;
}
