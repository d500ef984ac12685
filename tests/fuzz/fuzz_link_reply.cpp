// Fuzz target: the robot link's reply parser (parseLinkReply), as the workstation's driver
// uses it: a reply that parses must format and parse back.

#include <string>

#include "core/exec/robot_link.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  const std::string line = fuzz::asText(data, size);
  LinkReply reply;
  if (!fuzz::readsOrRefuses("parseLinkReply", [&] { reply = parseLinkReply(line); })) return 0;
  std::string written;
  fuzz::mustSucceed("formatLinkReply of a reply that was read",
                    [&] { written = formatLinkReply(reply); });
  fuzz::mustSucceed("parseLinkReply of what formatLinkReply wrote",
                    [&] { parseLinkReply(written); });
  return 0;
}
