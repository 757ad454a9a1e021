// Drift caught by a test: SB_CHECK(cond, FORMAT, args...) and SB_FAIL(FORMAT, args...) format their message
// with fmt, so FORMAT must be a string literal. A message formatted beforehand (fmt::format(...), a
// std::string, e.message()) would be formatted a second time, and a '{' of a file name or of a file's text in
// it turns the real error into fmt's "argument not found". Scans every C/C++ file of the source tree
// (SKELBLEND_SOURCE_DIR, without build folders), skipping comments and the macros' own definitions.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fs = std::filesystem;

namespace {

// The index just past the first argument of a call whose '(' ends at `i` (the ',' or ')'), skipping
// nested brackets, strings and character literals.
size_t end_of_argument(const std::string& s, size_t i) {
  int depth = 0;
  char quote = 0;
  for (; i < s.size(); ++i) {
    const char c = s[i];
    if (quote) {
      if (c == '\\')
        ++i;
      else if (c == quote)
        quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '(' || c == '[' || c == '{') {
      ++depth;
    } else if (c == ')' || c == ']' || c == '}') {
      if (depth == 0) return i;
      --depth;
    } else if (c == ',' && depth == 0) {
      return i;
    }
  }
  return i;
}

}  // namespace

TEST_CASE("SB_CHECK and SB_FAIL take their format as a string literal, never a formatted message", "[meta]") {
  int calls = 0;
  for (auto it = fs::recursive_directory_iterator(SKELBLEND_SOURCE_DIR); it != fs::recursive_directory_iterator();
       ++it) {
    const std::string name = it->path().filename().string();
    if (it->is_directory() && (name.rfind("build", 0) == 0 || name[0] == '.' || name == "node_modules")) {
      it.disable_recursion_pending();
      continue;
    }
    const std::string ext = it->path().extension().string();
    if (!it->is_regular_file() || (ext != ".h" && ext != ".cpp" && ext != ".cu" && ext != ".cuh")) continue;
    if (name == "test_check_messages.cpp") continue;  // this file names the macros in its own strings
    std::ifstream in(it->path());
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string s = ss.str();
    for (const std::string macro : {"SB_CHECK(", "SB_FAIL("}) {
      for (size_t p = s.find(macro); p != std::string::npos; p = s.find(macro, p + 1)) {
        if (p > 0 && (std::isalnum(static_cast<unsigned char>(s[p - 1])) || s[p - 1] == '_')) continue;
        const size_t bol = s.rfind('\n', p) + 1;  // npos + 1 == 0 on the first line
        const std::string before = s.substr(bol, p - bol);
        if (before.find("//") != std::string::npos || before.find("#define") != std::string::npos) continue;
        size_t a = p + macro.size();
        if (macro == "SB_CHECK(") a = end_of_argument(s, a) + 1;
        while (a < s.size() && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
        const size_t e = end_of_argument(s, a);
        const std::string format = s.substr(a, e - a);
        // A literal (possibly split over lines: "a" "b"), and nothing added to it at run time.
        bool literal = !format.empty() && format[0] == '"';
        for (size_t i = 0, q = 0; literal && i < format.size(); ++i) {
          if (format[i] == '\\' && q) {
            ++i;
          } else if (format[i] == '"') {
            q = !q;
          } else if (!q && !std::isspace(static_cast<unsigned char>(format[i]))) {
            literal = false;
          }
        }
        ++calls;
        INFO(fs::relative(it->path(), SKELBLEND_SOURCE_DIR).string()
             << ":" << std::count(s.begin(), s.begin() + static_cast<long>(p), '\n') + 1 << ": " << macro
             << format.substr(0, 80));
        CHECK(literal);
      }
    }
  }
  CHECK(calls > 500);  // the scan saw the tree
}
