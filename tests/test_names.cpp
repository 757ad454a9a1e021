// Suite hygiene: every test case name must survive ctest registration. catch_discover_tests turns the
// names into a CMake list, where a ';' splits a name and an unbalanced '[' or ']' swallows every later
// separator — merging many cases into one ctest entry that runs none of them.
#include <catch2/catch.hpp>

TEST_CASE("test suite: no test name contains a semicolon or a square bracket", "[meta]") {
  const auto& all = Catch::getRegistryHub().getTestCaseRegistry().getAllTests();
  CHECK(all.size() > 100);
  for (const auto& tc : all) {
    INFO(tc.getTestCaseInfo().name);
    CHECK(tc.getTestCaseInfo().name.find_first_of(";[]") == std::string::npos);
  }
}
