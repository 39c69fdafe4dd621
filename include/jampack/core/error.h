#pragma once
// One exception type for every user-facing failure. what() is a single line that says what is
// wrong and where (file:line, option name, particle index), meant to be printed as-is.
#include <stdexcept>
#include <string>

namespace jampack {
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// For the options' IsValid(std::string* why): keeps the message (when why is given), returns false.
inline bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}
}  // namespace jampack
