#include "core/common/format.hpp"

#include <charconv>
#include <system_error>

namespace handey {
namespace {

// std::to_chars with a precision writes what printf would in the C locale; it does not read the
// process's locale (the window sets LC_NUMERIC from the environment), so a message never gets a
// decimal comma. The buffer grows for the rare value that needs more than a line's worth.
std::string format(double value, std::chars_format form, int precision) {
  std::string text(64, '\0');
  for (;;) {
    const std::to_chars_result r =
        std::to_chars(text.data(), text.data() + text.size(), value, form, precision);
    if (r.ec == std::errc()) {
      text.resize(static_cast<std::size_t>(r.ptr - text.data()));
      return text;
    }
    text.resize(text.size() * 2);
  }
}

}  // namespace

std::string fixed(double value, int digits) {
  return format(value, std::chars_format::fixed, digits);
}

std::string shortNumber(double value, int significant) {
  return format(value, std::chars_format::general, significant);
}

std::string millimetres(double metres, int digits) {
  return fixed(metres * 1000.0, digits) + " mm";
}

std::string shortMillimetres(double metres) { return shortNumber(metres * 1000.0, 3) + " mm"; }

}  // namespace handey
