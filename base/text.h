// Small text helpers every layer uses, one copy each: ASCII lower case, trimming, a path's last component, base64.
// Locale-independent on purpose: names, flags and map tokens are ASCII, and the user's locale must not change what a
// file or a flag means. Checked by tests/base/test_text.cpp.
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

// RFC 4648 base64 with padding (data: URLs of the viewer page, glTF buffers).
inline std::string base64(const std::string& in) {
  static const char* tab = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(in[i]) << 16) | (static_cast<unsigned char>(in[i + 1]) << 8) |
                       static_cast<unsigned char>(in[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out += tab[(v >> s) & 63];
  }
  if (i < in.size()) {
    const bool two = i + 1 < in.size();
    const unsigned v =
        (static_cast<unsigned char>(in[i]) << 16) | (two ? static_cast<unsigned char>(in[i + 1]) << 8 : 0);
    out += tab[(v >> 18) & 63];
    out += tab[(v >> 12) & 63];
    out += two ? tab[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

}  // namespace sb::text
