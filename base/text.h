// Small text helpers every layer uses, one copy each: ASCII lower case, trimming, a path's last
// component. Locale-independent on purpose: names, flags and map tokens are ASCII, and the user's locale
// must not change what a file or a flag means. Checked by tests/base/test_text.cpp.
#pragma once
#include <string>

namespace sb::text {

// 'A'..'Z' to 'a'..'z'; every other byte (UTF-8 included) unchanged.
inline std::string lower(std::string s) {
  for (char& c : s)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return s;
}

// `s` without the leading and trailing characters of `ws` (space, tab, CR and LF unless told).
inline std::string trim(const std::string& s, const char* ws = " \t\r\n") {
  const size_t a = s.find_first_not_of(ws);
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(ws);
  return s.substr(a, b - a + 1);
}

// The last component of a '/'-separated path ("dir/a.bvh" -> "a.bvh"; no slash: the path itself).
inline std::string base_name(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace sb::text
