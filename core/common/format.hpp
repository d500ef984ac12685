#pragma once
// Numbers written into messages and reports. Messages are compared byte for byte (by the tests
// and by the programs that read them), so every number is written by these few functions, each
// equal to one printf conversion in the C locale whatever locale the process runs in.

#include <string>

namespace handey {

/// printf "%.*f": `digits` digits after the point ("0.500" for fixed(0.5, 3)).
std::string fixed(double value, int digits);

/// printf "%.*g": at most `significant` significant digits, trailing zeros dropped, an exponent
/// for very large or small values; what a std::ostream writes with precision(significant).
std::string shortNumber(double value, int significant = 6);

/// A length given in metres, written in millimetres with `digits` decimals: "12.50 mm".
std::string millimetres(double metres, int digits);

/// A length given in metres, written in millimetres to 3 significant digits: "12.5 mm".
std::string shortMillimetres(double metres);

}  // namespace handey
