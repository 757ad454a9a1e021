// The tests' temporary directories (tests/support/temp_dir.h): each is new and empty, and its registry
// removes it with everything in it when the process ends, so test runs leave nothing in /tmp.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "support/temp_dir.h"

namespace fs = std::filesystem;

TEST_CASE("test support: a temporary directory is new, empty and registered for removal", "[support]") {
  const std::string a = sb::test::temp_dir(), b = sb::test::temp_dir();
  CHECK(a != b);
  CHECK(fs::is_directory(a));
  CHECK(fs::is_empty(a));
  const auto& dirs = sb::test::temp_dir_registry().dirs;
  CHECK(std::find(dirs.begin(), dirs.end(), a) != dirs.end());
  CHECK(std::find(dirs.begin(), dirs.end(), b) != dirs.end());
}

TEST_CASE("test support: the registry removes its directories with their files", "[support]") {
  if (std::getenv("SKELBLEND_KEEP_TEST_DIRS")) {
    WARN("SKELBLEND_KEEP_TEST_DIRS is set: the registry keeps its directories by request");
    return;
  }
  std::string d;
  {
    sb::test::TempDirRegistry r;
    char tmpl[] = "/tmp/sb_test_dir_XXXXXX";
    REQUIRE(mkdtemp(tmpl) != nullptr);
    d = tmpl;
    fs::create_directory(d + "/sub");
    std::ofstream(d + "/sub/file.txt") << "x";
    r.dirs.push_back(d);
    REQUIRE(fs::exists(d + "/sub/file.txt"));
  }
  CHECK_FALSE(fs::exists(d));
}
