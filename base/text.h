// Small text helpers every layer uses, one copy each: ASCII lower case, trimming, a path's last component, base64
// both ways, percent-decoding.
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

// RFC 4648 base64 of in[from..] (padding optional) into out; false on any other character (a glTF's data: URIs).
inline bool base64_decode(const std::string& in, size_t from, std::string& out) {
  out.clear();
  out.reserve((in.size() - from) / 4 * 3);
  unsigned v = 0;
  int bits = 0;
  for (size_t k = from; k < in.size(); ++k) {
    const char c = in[k];
    int d;
    if (c >= 'A' && c <= 'Z')
      d = c - 'A';
    else if (c >= 'a' && c <= 'z')
      d = c - 'a' + 26;
    else if (c >= '0' && c <= '9')
      d = c - '0' + 52;
    else if (c == '+')
      d = 62;
    else if (c == '/')
      d = 63;
    else if (c == '=') {
      for (size_t r = k; r < in.size(); ++r)
        if (in[r] != '=') return false;
      break;
    } else {
      return false;
    }
    v = (v << 6) | static_cast<unsigned>(d);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((v >> bits) & 0xFF);
    }
  }
  return true;
}

// RFC 3986 percent-decoding of a relative reference: "my%20clip.bin" is "my clip.bin"; a '%' not followed by
// two hex digits stays as it is.
inline std::string percent_decoded(const std::string& u) {
  const auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string name;
  for (size_t k = 0; k < u.size(); ++k) {
    if (u[k] == '%' && k + 2 < u.size() && hex(u[k + 1]) >= 0 && hex(u[k + 2]) >= 0) {
      name += static_cast<char>(hex(u[k + 1]) * 16 + hex(u[k + 2]));
      k += 2;
    } else {
      name += u[k];
    }
  }
  return name;
}

}  // namespace sb::text
