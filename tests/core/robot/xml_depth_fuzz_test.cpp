// The XML-depth fuzz target (tests/fuzz/fuzz_xml_depth.cpp) run on seeded inputs in the
// ordinary build: libFuzzer needs clang, which a plain build may not have, and its property
// (a text nested deeper than kMaxXmlDepth is refused for its depth before it is parsed, any
// other is read or refused with InputError, never a crash) must hold here too. A finding
// aborts, as under libFuzzer.

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "tests/fuzz/fuzz_xml_depth.cpp"

namespace handey {
namespace {

TEST(XmlDepthFuzz, SeededInputsAreRefusedForDepthExactlyWhenTooDeep) {
  std::mt19937 rng(20261225);
  int deep = 0;
  for (int run = 0; run < 300; ++run) {
    // Mostly openings (a byte % 8 < 3), so that a third of the inputs pass the limit.
    std::vector<uint8_t> bytes(static_cast<size_t>(rng() % 700));
    int opened = 0;
    for (uint8_t& b : bytes) {
      b = static_cast<uint8_t>(rng());
      opened += (b % 8) < 3;
    }
    deep += opened > kMaxXmlDepth;
    ASSERT_EQ(LLVMFuzzerTestOneInput(bytes.data(), bytes.size()), 0);
  }
  EXPECT_GT(deep, 30) << "too few inputs beyond the limit to test the refusal";
  // At the limit and one past it, with nothing but openings.
  std::vector<uint8_t> at(kMaxXmlDepth - 1, 0), past(kMaxXmlDepth, 0);
  ASSERT_EQ(LLVMFuzzerTestOneInput(at.data(), at.size()), 0);
  ASSERT_EQ(LLVMFuzzerTestOneInput(past.data(), past.size()), 0);
}

}  // namespace
}  // namespace handey
