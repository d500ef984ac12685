#include "core/common/format.hpp"

#include <gtest/gtest.h>

#include <clocale>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace handey {
namespace {

std::string printed(const char* format, int precision, double value) {
  char text[512];
  std::snprintf(text, sizeof text, format, precision, value);
  return text;
}

// The values messages carry: small and large, negative, rounding halves, zero of both signs.
const std::vector<double> kValues = {0.0,    -0.0,        1.0,  -1.0,       0.5,
                                     0.125,  2.5,         1e-9, 0.00012345, 3.14159265358979,
                                     123.45, 1234567.891, 1e21, -2.675,     0.1 + 0.2,
                                     1e-300, 9.999999999, 42.0, -0.0004999, 6.02214076e23};

TEST(Format, FixedIsPrintfF) {
  for (double v : kValues) {
    for (int digits : {0, 1, 2, 3, 4, 6, 9}) {
      EXPECT_EQ(fixed(v, digits), printed("%.*f", digits, v)) << v << " " << digits;
    }
  }
}

TEST(Format, ShortNumberIsPrintfGAndAStreamsDefault) {
  for (double v : kValues) {
    for (int significant : {3, 4, 6, 12, 17}) {
      EXPECT_EQ(shortNumber(v, significant), printed("%.*g", significant, v)) << v;
      std::ostringstream out;
      out.precision(significant);
      out << v;
      EXPECT_EQ(shortNumber(v, significant), out.str()) << v;
    }
  }
  EXPECT_EQ(shortNumber(0.1), "0.1");
  EXPECT_EQ(shortNumber(1234567.0), "1.23457e+06");
}

TEST(Format, NonFiniteValuesAreWrittenAsPrintfDoes) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(fixed(inf, 2), "inf");
  EXPECT_EQ(fixed(-inf, 2), "-inf");
  EXPECT_EQ(shortNumber(std::nan("")), printed("%.*g", 6, std::nan("")));
}

TEST(Format, HugeValuesAreWrittenInFull) {
  EXPECT_EQ(fixed(1e300, 2), printed("%.*f", 2, 1e300));
  EXPECT_EQ(fixed(std::numeric_limits<double>::max(), 17),
            printed("%.*f", 17, std::numeric_limits<double>::max()));
}

TEST(Format, Millimetres) {
  EXPECT_EQ(millimetres(0.0125, 2), "12.50 mm");
  EXPECT_EQ(millimetres(0.0125, 1), printed("%.*f", 1, 0.0125 * 1000.0) + " mm");
  EXPECT_EQ(shortMillimetres(0.0125), "12.5 mm");
  EXPECT_EQ(shortMillimetres(0.123456), "123 mm");
}

// The window takes LC_NUMERIC from the environment; a message keeps its decimal point.
TEST(Format, IgnoresTheProcessLocale) {
  const char* set = std::setlocale(LC_NUMERIC, "de_DE.UTF-8");
  if (set == nullptr) set = std::setlocale(LC_NUMERIC, "fr_FR.UTF-8");
  if (set == nullptr) GTEST_SKIP() << "no locale with a decimal comma installed";
  EXPECT_EQ(fixed(1.5, 2), "1.50");
  EXPECT_EQ(shortNumber(1.5), "1.5");
  std::setlocale(LC_NUMERIC, "C");
}

}  // namespace
}  // namespace handey
