// The binary as a child process of the test, for what needs its pid (signals, SIGSTOP, timing): spawn
// it with its standard streams on files, wait for a condition while it runs or for its exit, each with a
// time limit that kills it rather than leave an orphan. SKELBLEND_BINARY is defined by CMake.
#pragma once
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace sb::test {

// `skelblend ARGS...`: stdin from /dev/null, stdout to `out`, stderr to `err`, with extra environment
// variables NAME=VALUE.
inline pid_t spawn(const std::vector<std::string>& args, const std::string& err,
                   const std::vector<std::string>& env = {}, const std::string& out = "/dev/null") {
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int null = ::open("/dev/null", O_RDWR), o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644),
              e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(null, 0);
    ::dup2(o, 1);
    ::dup2(e, 2);
    for (const auto& v : env) ::putenv(const_cast<char*>(v.c_str()));
    std::vector<char*> argv{const_cast<char*>(SKELBLEND_BINARY)};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(SKELBLEND_BINARY, argv.data());
    ::_exit(127);
  }
  return pid;
}

// A waitpid status as an exit code, or -signo for a child a signal ended.
inline int exit_code(int st) { return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st); }

// Waits for the child (killing it after `limit`); its exit code, or -signo.
inline int wait_exit(pid_t pid, std::chrono::seconds limit = std::chrono::seconds(120)) {
  const auto t0 = std::chrono::steady_clock::now();
  int st = 0;
  while (::waitpid(pid, &st, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() - t0 > limit) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &st, 0);
      FAIL("the child did not exit in time");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return exit_code(st);
}

// Waits until `pred` holds while the child runs; kills it and fails if it exits or takes minutes.
template <class Pred>
void wait_until(pid_t pid, Pred pred) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!pred()) {
    int st = 0;
    const bool running = ::waitpid(pid, &st, WNOHANG) == 0;
    const bool late = std::chrono::steady_clock::now() - t0 > std::chrono::minutes(3);
    if (running && late) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &st, 0);
    }
    REQUIRE(running);
    REQUIRE_FALSE(late);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

}  // namespace sb::test
