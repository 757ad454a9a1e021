// The one error type and check macro of skelblend. Every layer throws sb::Error; messages start with
// "[op_or_module]" so the user sees who complained. SB_CHECK adds the source file and line in debug-style
// detail (what()) while message() keeps the user-facing one-liner.
#pragma once
#include <fmt/format.h>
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

// SB_CHECK(cond, "[op] expected {}, got {}", a, b): throws sb::Error carrying file and line.
#define SB_CHECK(cond, ...)                                                     \
  do {                                                                          \
    if (!(cond)) ::sb::throw_error(__FILE__, __LINE__, ::fmt::format(__VA_ARGS__)); \
  } while (0)
#define SB_FAIL(...) ::sb::throw_error(__FILE__, __LINE__, ::fmt::format(__VA_ARGS__))
