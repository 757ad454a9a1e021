// The one error type of skelblend: every layer throws sb::Error, whose message starts with
// "[op_or_module]" so the user sees who complained; the source file and line of the throw travel with
// it. Thrown through SB_CHECK / SB_FAIL (base/check.h). Checked by every test that expects an error
// message (CHECK_THROWS_WITH ... "[op]").
#pragma once
#include <stdexcept>
#include <string>

namespace sb {

class Error : public std::runtime_error {
 public:
  Error(std::string message, const char* file = nullptr, int line = 0)
      : std::runtime_error(message), message_(std::move(message)), file_(file ? file : ""), line_(line) {}
  // The user-facing text ("[module] what went wrong").
  const std::string& message() const { return message_; }
  const std::string& source_file() const { return file_; }
  int source_line() const { return line_; }

 private:
  std::string message_, file_;
  int line_;
};

[[noreturn]] inline void throw_error(const char* file, int line, std::string msg) {
  throw Error(std::move(msg), file, line);
}

}  // namespace sb
