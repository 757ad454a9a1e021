// The shared limits' checks (io/limits.h).
#include "io/limits.h"

#include "base/check.h"

namespace sb::io::limits {

namespace {

// Length of the valid UTF-8 character at s[i], or 0 if the bytes there are not one.
size_t utf8_length(std::string_view s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned c = b(i);
  if (c < 0x80) return 1;
  size_t n;
  unsigned cp, min;
  if ((c & 0xE0) == 0xC0) {
    n = 2, cp = c & 0x1F, min = 0x80;
  } else if ((c & 0xF0) == 0xE0) {
    n = 3, cp = c & 0x0F, min = 0x800;
  } else if ((c & 0xF8) == 0xF0) {
    n = 4, cp = c & 0x07, min = 0x10000;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  for (size_t k = 1; k < n; ++k) {
    if ((b(i + k) & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (b(i + k) & 0x3F);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

}  // namespace

bool valid_utf8(std::string_view s) {
  for (size_t i = 0; i < s.size();) {
    const size_t n = utf8_length(s, i);
    if (n == 0) return false;
    i += n;
  }
  return true;
}

std::string printable(std::string_view s, size_t max_bytes) {
  std::string o;
  size_t i = 0;
  for (; i < s.size() && i < max_bytes;) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const size_t n = utf8_length(s, i);
    if (c == 0) {
      o += "\\0";
    } else if (c == '\\') {
      o += "\\\\";
    } else if (c < 0x20 || c == 0x7F || n == 0) {
      o += fmt::format("\\x{:02x}", c);
    } else {
      o.append(s.substr(i, n));
      i += n;
      continue;
    }
    ++i;
  }
  if (i < s.size()) o += fmt::format("... ({} bytes)", s.size());
  return o;
}

std::string joint_name_problem(std::string_view n) {
  if (n.empty()) return "is empty";
  if (n.size() > kMaxJointNameBytes) return fmt::format("is {} bytes long, at most {}", n.size(), kMaxJointNameBytes);
  for (size_t i = 0; i < n.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(n[i]);
    if (c < 0x20 || c == 0x7F)
      return fmt::format("holds the control character {} at byte {}",
                         c == 0 ? std::string("NUL") : fmt::format("0x{:02x}", c), i);
    if (c == '{') return fmt::format("holds '{{' at byte {}", i);
  }
  if (!valid_utf8(n)) return "is not valid UTF-8";
  if (n.front() == ' ' || n.back() == ' ' || n.find("  ") != std::string_view::npos)
    return "has leading, trailing or doubled spaces";
  return "";
}

}  // namespace sb::io::limits
