// The one error type of skelblend: every layer throws sb::Error, whose message starts with
// "[op_or_module]" so the user sees who complained (the message names the file, line or value at fault
// itself). Thrown through SB_CHECK / SB_FAIL (base/check.h). Checked by every test that expects an error
// message (CHECK_THROWS_WITH ... "[op]").
#pragma once
#include <stdexcept>
#include <string>

namespace sb {

class Error : public std::runtime_error {
 public:
  explicit Error(std::string message) : std::runtime_error(message), message_(std::move(message)) {}
  // The user-facing text ("[module] what went wrong").
  const std::string& message() const { return message_; }

 private:
  std::string message_;
};

[[noreturn]] inline void throw_error(std::string msg) { throw Error(std::move(msg)); }

}  // namespace sb
