#pragma once
// Errors raised at the boundary when a file or a user gives bad input. The message always
// names where the problem is (file, field, value) so the operator can fix it.

#include <stdexcept>
#include <string>

namespace handey {

/// Bad input from a file or an argument. what() reads "FILE: FIELD: MESSAGE" (parts that are
/// empty are left out), so it can be printed to the user as it is.
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string field, std::string message);

  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  const std::string& detail() const { return detail_; }

 private:
  std::string file_;
  std::string field_;
  std::string detail_;
};

}  // namespace handey

/// Entry-point check: throws handey::InputError(file, field, message) unless cond holds.
#define HANDEY_THROW_UNLESS(cond, file, field, message)            \
  do {                                                             \
    if (!(cond)) throw ::handey::InputError(file, field, message); \
  } while (false)
