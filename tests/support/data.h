// Shared test-data lookup: where the real BVH files are, and how a test that needs them behaves when
// they are missing (skipped with a reason locally, failed under CI=true so CI never passes vacuously).
// Lookup order: $SKELBLEND_DATA; <source dir>/../shared/data/bvh; ../shared/data/bvh and shared/data/bvh
// relative to the current directory.
#pragma once
#include <sys/stat.h>

#include <cstdlib>
#include <optional>
#include <string>

namespace sb::test {

inline bool is_directory(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

inline bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

// Why data_dir() found nothing (for the skip/fail message).
inline std::string data_missing_reason() {
  const char* env = std::getenv("SKELBLEND_DATA");
  if (env && *env) return std::string("SKELBLEND_DATA=") + env + " is not a directory";
  std::string tried;
#ifdef SKELBLEND_SOURCE_DIR
  tried = std::string(SKELBLEND_SOURCE_DIR) + "/../shared/data/bvh, ";
#endif
  return "no BVH data found (set SKELBLEND_DATA; tried " + tried + "../shared/data/bvh, shared/data/bvh)";
}

inline std::optional<std::string> data_dir() {
  const char* env = std::getenv("SKELBLEND_DATA");
  if (env && *env) return is_directory(env) ? std::optional<std::string>(env) : std::nullopt;
#ifdef SKELBLEND_SOURCE_DIR
  {
    const std::string p = std::string(SKELBLEND_SOURCE_DIR) + "/../shared/data/bvh";
    if (is_directory(p)) return p;
  }
#endif
  for (const char* p : {"../shared/data/bvh", "shared/data/bvh"})
    if (is_directory(p)) return std::string(p);
  return std::nullopt;
}

}  // namespace sb::test

// In a Catch2 TEST_CASE: binds `var` to the data directory, or skips the test (WARN + return) with the
// reason; under CI=true it FAILs instead (issue 2: CI must not skip data tests silently).
#define SB_REQUIRE_DATA(var)                                                            \
  const auto var##_found = ::sb::test::data_dir();                                      \
  if (!var##_found) {                                                                   \
    if (::sb::test::in_ci()) FAIL("CI=true but " << ::sb::test::data_missing_reason()); \
    WARN("skipped: " << ::sb::test::data_missing_reason());                             \
    return;                                                                             \
  }                                                                                     \
  const std::string var = *var##_found
