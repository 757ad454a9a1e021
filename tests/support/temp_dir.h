// Private temporary directories for tests, removed with everything in them when the test process ends, so
// a test run leaves nothing behind in /tmp. SKELBLEND_KEEP_TEST_DIRS=1 keeps them (to look at a failing
// test's files). Checked by tests/support/test_temp_dir.cpp.
#pragma once
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

namespace sb::test {

// The directories made so far by this process (a forked child that exits normally removes nothing).
struct TempDirRegistry {
  std::mutex m;
  std::vector<std::string> dirs;
  const pid_t owner = ::getpid();
  ~TempDirRegistry() {
    if (::getpid() != owner || std::getenv("SKELBLEND_KEEP_TEST_DIRS")) return;
    for (const auto& d : dirs) {
      std::error_code ec;
      std::filesystem::remove_all(d, ec);
    }
  }
};

inline TempDirRegistry& temp_dir_registry() {
  static TempDirRegistry r;
  return r;
}

// A new empty directory /tmp/sb_test_dir_XXXXXX, removed at the process's end.
inline std::string temp_dir() {
  char tmpl[] = "/tmp/sb_test_dir_XXXXXX";
  const char* d = mkdtemp(tmpl);
  REQUIRE(d != nullptr);
  TempDirRegistry& r = temp_dir_registry();
  std::lock_guard<std::mutex> lock(r.m);
  r.dirs.emplace_back(d);
  return d;
}

}  // namespace sb::test
