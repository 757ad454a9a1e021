// The strict JSON reader and the writer (io/json.h). The reader is a recursive-descent parser over
// bytes with an explicit depth limit (so a hostile "[[[[..." cannot overflow the stack) and line/column
// tracking (columns count UTF-8 characters, not bytes). Numbers are validated against the JSON grammar
// first and only then converted with std::from_chars, which is locale-independent, unlike strtod.
// Checked by tests/io/test_json.cpp (including a fuzz test).
#include "io/json.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <unordered_set>

#include "kernels/check.h"

namespace sb::io::json {

const char* type_name(Type t) {
  switch (t) {
    case Type::null:
      return "null";
    case Type::boolean:
      return "a boolean";
    case Type::number:
      return "a number";
    case Type::string:
      return "a string";
    case Type::array:
      return "an array";
    case Type::object:
      return "an object";
  }
  return "?";
}

// ---- Value -------------------------------------------------------------------------------------------

Value::Value(double d) : type_(Type::number), num_(d), str_(format_number(d)) {}

Value Value::array(Array items) {
  Value v;
  v.type_ = Type::array;
  v.arr_ = std::move(items);
  return v;
}

Value Value::object(Object members) {
  Value v;
  v.type_ = Type::object;
  v.obj_ = std::move(members);
  return v;
}

std::string Value::where() const {
  if (line_ <= 0) return "value built in code";
  return "line " + std::to_string(line_) + ", column " + std::to_string(column_);
}

namespace {
[[noreturn]] void wrong_type(const Value& v, Type want) {
  SB_FAIL("[json] {}: expected {}, got {}", v.where(), type_name(want), type_name(v.type()));
}

bool is_integer_text(const std::string& s) {
  size_t i = (!s.empty() && s[0] == '-') ? 1 : 0;
  if (i >= s.size()) return false;
  for (; i < s.size(); ++i)
    if (s[i] < '0' || s[i] > '9') return false;
  return true;
}
}  // namespace

bool Value::is_integer() const {
  if (type_ != Type::number) return false;
  if (is_integer_text(str_)) {
    int64_t out = 0;
    auto r = std::from_chars(str_.data(), str_.data() + str_.size(), out);
    return r.ec == std::errc() && r.ptr == str_.data() + str_.size();
  }
  // 2.0 or 1e3: integral and inside int64 (2^63 itself is not).
  return std::isfinite(num_) && std::floor(num_) == num_ && num_ >= -9223372036854775808.0 &&
         num_ < 9223372036854775808.0;
}

bool Value::as_bool() const {
  if (type_ != Type::boolean) wrong_type(*this, Type::boolean);
  return bool_;
}

double Value::as_number() const {
  if (type_ != Type::number) wrong_type(*this, Type::number);
  return num_;
}

int64_t Value::as_int() const {
  if (type_ != Type::number) wrong_type(*this, Type::number);
  SB_CHECK(is_integer(), "[json] {}: expected an integer, got {}", where(), str_);
  if (is_integer_text(str_)) {  // exact even beyond 2^53
    int64_t out = 0;
    std::from_chars(str_.data(), str_.data() + str_.size(), out);
    return out;
  }
  return static_cast<int64_t>(num_);
}

uint64_t Value::as_uint64() const {
  if (type_ != Type::number) wrong_type(*this, Type::number);
  uint64_t out = 0;
  const char* b = str_.data();
  const char* e = b + str_.size();
  if (is_integer_text(str_) && str_[0] != '-') {
    auto r = std::from_chars(b, e, out);
    SB_CHECK(r.ec == std::errc() && r.ptr == e, "[json] {}: {} does not fit an unsigned 64-bit integer", where(), str_);
    return out;
  }
  SB_CHECK(std::isfinite(num_) && std::floor(num_) == num_ && num_ >= 0 && num_ < 18446744073709551616.0,
           "[json] {}: expected a non-negative integer, got {}", where(), str_);
  return static_cast<uint64_t>(num_);
}

const std::string& Value::as_string() const {
  if (type_ != Type::string) wrong_type(*this, Type::string);
  return str_;
}

const Value::Array& Value::as_array() const {
  if (type_ != Type::array) wrong_type(*this, Type::array);
  return arr_;
}

const Value::Object& Value::as_object() const {
  if (type_ != Type::object) wrong_type(*this, Type::object);
  return obj_;
}

size_t Value::size() const {
  if (type_ == Type::array) return arr_.size();
  if (type_ == Type::object) return obj_.size();
  SB_FAIL("[json] {}: size() of {}", where(), type_name(type_));
}

const Value& Value::operator[](size_t i) const {
  const Array& a = as_array();
  SB_CHECK(i < a.size(), "[json] {}: index {} outside an array of {}", where(), i, a.size());
  return a[i];
}

const Value* Value::find(const std::string& key) const {
  for (const auto& m : as_object())
    if (m.first == key) return &m.second;
  return nullptr;
}

const Value& Value::at(const std::string& key) const {
  const Value* v = find(key);
  SB_CHECK(v != nullptr, "[json] {}: missing key {}", where(), quote(key));
  return *v;
}

Value& Value::push(Value v) {
  if (type_ == Type::null) type_ = Type::array;
  if (type_ != Type::array) wrong_type(*this, Type::array);
  arr_.push_back(std::move(v));
  return arr_.back();
}

Value& Value::set(const std::string& key, Value v) {
  if (type_ == Type::null) type_ = Type::object;
  if (type_ != Type::object) wrong_type(*this, Type::object);
  for (auto& m : obj_)
    if (m.first == key) {
      m.second = std::move(v);
      return m.second;
    }
  obj_.emplace_back(key, std::move(v));
  return obj_.back().second;
}

bool Value::operator==(const Value& o) const {
  if (type_ != o.type_) return false;
  switch (type_) {
    case Type::null:
      return true;
    case Type::boolean:
      return bool_ == o.bool_;
    case Type::number:
      return num_ == o.num_;
    case Type::string:
      return str_ == o.str_;
    case Type::array:
      return arr_ == o.arr_;
    case Type::object:
      if (obj_.size() != o.obj_.size()) return false;
      for (const auto& m : obj_) {
        const Value* other = o.find(m.first);
        if (!other || !(*other == m.second)) return false;
      }
      return true;
  }
  return false;
}

// ---- reader ------------------------------------------------------------------------------------------

class Parser {
 public:
  explicit Parser(const std::string& text) : s_(text) {}

  Value document() {
    skip_ws();
    SB_CHECK(pos_ < s_.size(), "[json] line {}, column {}: empty document", line_, col_);
    Value v = value(0);
    skip_ws();
    if (pos_ < s_.size()) fail("unexpected {} after the document's value", describe_here());
    return v;
  }

 private:
  static constexpr int kMaxDepth = 256;
  const std::string& s_;
  size_t pos_ = 0;
  int line_ = 1, col_ = 1;

  template <class... A>
  [[noreturn]] void fail(const char* fmt_str, A&&... args) const {
    SB_FAIL("[json] line {}, column {}: {}", line_, col_, fmt::format(fmt::runtime(fmt_str), std::forward<A>(args)...));
  }

  int peek() const { return pos_ < s_.size() ? static_cast<unsigned char>(s_[pos_]) : -1; }
  void advance() {
    const unsigned char c = static_cast<unsigned char>(s_[pos_++]);
    if (c == '\n') {
      ++line_;
      col_ = 1;
    } else if ((c & 0xC0) != 0x80) {  // UTF-8 continuation bytes do not start a new column
      ++col_;
    }
  }
  std::string describe_here() const {
    const int c = peek();
    if (c < 0) return "end of input";
    if (c < 0x20 || c >= 0x7F) return fmt::format("byte 0x{:02x}", c);
    return fmt::format("'{}'", static_cast<char>(c));
  }
  void skip_ws() {
    for (int c = peek(); c == ' ' || c == '\t' || c == '\n' || c == '\r'; c = peek()) advance();
  }
  void expect_word(const char* w) {
    for (const char* p = w; *p; ++p) {
      if (peek() != static_cast<unsigned char>(*p)) fail("invalid literal (expected '{}')", w);
      advance();
    }
  }

  Value value(int depth) {
    if (depth >= kMaxDepth) fail("nesting deeper than {}", kMaxDepth);
    const int line = line_, col = col_;
    Value v;
    switch (peek()) {
      case '{':
        v = object(depth);
        break;
      case '[':
        v = array(depth);
        break;
      case '"':
        v.type_ = Type::string;
        v.str_ = string();
        break;
      case 't':
        expect_word("true");
        v = Value(true);
        break;
      case 'f':
        expect_word("false");
        v = Value(false);
        break;
      case 'n':
        expect_word("null");
        break;
      default:
        if (peek() == '-' || (peek() >= '0' && peek() <= '9')) {
          v = number();
          break;
        }
        fail("expected a value, got {}", describe_here());
    }
    v.line_ = line;
    v.column_ = col;
    return v;
  }

  Value object(int depth) {
    Value v = Value::object();
    std::unordered_set<std::string> keys;
    advance();  // '{'
    skip_ws();
    if (peek() == '}') {
      advance();
      return v;
    }
    for (;;) {
      skip_ws();
      if (peek() != '"') fail("expected a string key, got {}", describe_here());
      const int kl = line_, kc = col_;
      std::string key = string();
      if (!keys.insert(key).second) SB_FAIL("[json] line {}, column {}: duplicate key {}", kl, kc, quote(key));
      skip_ws();
      if (peek() != ':') fail("expected ':' after a key, got {}", describe_here());
      advance();
      skip_ws();
      v.obj_.emplace_back(std::move(key), value(depth + 1));
      skip_ws();
      if (peek() == ',') {
        advance();
        skip_ws();
        if (peek() == '}') fail("trailing comma before '}}'");
        continue;
      }
      if (peek() == '}') {
        advance();
        return v;
      }
      fail("expected ',' or '}}' in an object, got {}", describe_here());
    }
  }

  Value array(int depth) {
    Value v = Value::array();
    advance();  // '['
    skip_ws();
    if (peek() == ']') {
      advance();
      return v;
    }
    for (;;) {
      skip_ws();
      v.arr_.push_back(value(depth + 1));
      skip_ws();
      if (peek() == ',') {
        advance();
        skip_ws();
        if (peek() == ']') fail("trailing comma before ']'");
        continue;
      }
      if (peek() == ']') {
        advance();
        return v;
      }
      fail("expected ',' or ']' in an array, got {}", describe_here());
    }
  }

  unsigned hex4() {
    unsigned u = 0;
    for (int i = 0; i < 4; ++i) {
      const int c = peek();
      unsigned d;
      if (c >= '0' && c <= '9')
        d = c - '0';
      else if (c >= 'a' && c <= 'f')
        d = c - 'a' + 10;
      else if (c >= 'A' && c <= 'F')
        d = c - 'A' + 10;
      else
        fail("expected 4 hex digits after \\u");
      u = u * 16 + d;
      advance();
    }
    return u;
  }

  static void put_utf8(std::string& out, unsigned cp) {
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }

  // One raw UTF-8 character (first byte >= 0x80), validated: no overlong forms, no surrogates, <= U+10FFFF.
  void utf8_char(std::string& out) {
    const unsigned char b0 = static_cast<unsigned char>(s_[pos_]);
    int n;
    unsigned cp, min;
    if (b0 >= 0xC2 && b0 <= 0xDF)
      n = 1, cp = b0 & 0x1F, min = 0x80;
    else if (b0 >= 0xE0 && b0 <= 0xEF)
      n = 2, cp = b0 & 0x0F, min = 0x800;
    else if (b0 >= 0xF0 && b0 <= 0xF4)
      n = 3, cp = b0 & 0x07, min = 0x10000;
    else
      fail("invalid UTF-8 byte 0x{:02x} in a string", b0);
    if (pos_ + n >= s_.size()) fail("truncated UTF-8 character in a string");
    for (int i = 1; i <= n; ++i) {
      const unsigned char b = static_cast<unsigned char>(s_[pos_ + i]);
      if ((b & 0xC0) != 0x80) fail("invalid UTF-8 continuation byte 0x{:02x} in a string", b);
      cp = (cp << 6) | (b & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) fail("invalid UTF-8 character in a string");
    for (int i = 0; i <= n; ++i) {
      out += s_[pos_];
      advance();
    }
  }

  std::string string() {
    std::string out;
    advance();  // opening quote
    for (;;) {
      const int c = peek();
      if (c < 0) fail("unterminated string");
      if (c == '"') {
        advance();
        return out;
      }
      if (c < 0x20) fail("unescaped control character 0x{:02x} in a string", c);
      if (c >= 0x80) {
        utf8_char(out);
        continue;
      }
      if (c != '\\') {
        out += static_cast<char>(c);
        advance();
        continue;
      }
      advance();  // backslash
      const int e = peek();
      switch (e) {
        case '"':
          out += '"';
          break;
        case '\\':
          out += '\\';
          break;
        case '/':
          out += '/';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'n':
          out += '\n';
          break;
        case 'r':
          out += '\r';
          break;
        case 't':
          out += '\t';
          break;
        case 'u': {
          advance();
          unsigned cp = hex4();
          if (cp >= 0xDC00 && cp <= 0xDFFF) fail("lone low surrogate \\u{:04x}", cp);
          if (cp >= 0xD800 && cp <= 0xDBFF) {
            if (peek() != '\\') fail("high surrogate \\u{:04x} not followed by a low one", cp);
            advance();
            if (peek() != 'u') fail("high surrogate \\u{:04x} not followed by a low one", cp);
            advance();
            const unsigned lo = hex4();
            if (lo < 0xDC00 || lo > 0xDFFF) fail("high surrogate \\u{:04x} followed by \\u{:04x}", cp, lo);
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          }
          put_utf8(out, cp);
          continue;  // hex4 already advanced
        }
        default:
          fail("invalid escape: backslash followed by {}", describe_here());
      }
      advance();
    }
  }

  Value number() {
    const size_t start = pos_;
    auto digits = [&] {
      size_t n = 0;
      while (peek() >= '0' && peek() <= '9') advance(), ++n;
      return n;
    };
    if (peek() == '-') advance();
    if (peek() == '0') {
      advance();
      if (peek() >= '0' && peek() <= '9') fail("leading zeros are not allowed in numbers");
    } else if (digits() == 0) {
      fail("expected a digit, got {}", describe_here());
    }
    if (peek() == '.') {
      advance();
      if (digits() == 0) fail("expected a digit after '.', got {}", describe_here());
    }
    if (peek() == 'e' || peek() == 'E') {
      advance();
      if (peek() == '+' || peek() == '-') advance();
      if (digits() == 0) fail("expected a digit in the exponent, got {}", describe_here());
    }
    Value v;
    v.type_ = Type::number;
    v.str_ = s_.substr(start, pos_ - start);
    const char* b = v.str_.data();
    const char* e = b + v.str_.size();
    auto r = std::from_chars(b, e, v.num_);
    if (r.ec == std::errc::result_out_of_range) {
      // Overflow is an error; underflow (1e-400) is just a tiny number and reads as a signed zero.
      if (magnitude_exponent(v.str_) >= 0) fail("number {} is out of range", v.str_);
      v.num_ = v.str_[0] == '-' ? -0.0 : 0.0;
    } else if (r.ec != std::errc() || r.ptr != e) {
      fail("cannot read number {}", v.str_);
    }
    if (!std::isfinite(v.num_)) fail("number {} is out of range", v.str_);
    return v;
  }

  // Decimal exponent of the leading significant digit of a grammar-valid number (saturating).
  static int64_t magnitude_exponent(const std::string& t) {
    size_t i = t[0] == '-' ? 1 : 0;
    int64_t int_len = 0, first_nz = -1, idx = 0;
    for (; i < t.size() && t[i] >= '0' && t[i] <= '9'; ++i, ++idx, ++int_len)
      if (first_nz < 0 && t[i] != '0') first_nz = idx;
    if (i < t.size() && t[i] == '.')
      for (++i; i < t.size() && t[i] >= '0' && t[i] <= '9'; ++i, ++idx)
        if (first_nz < 0 && t[i] != '0') first_nz = idx;
    if (first_nz < 0) return std::numeric_limits<int64_t>::min();  // zero
    int64_t ex = 0;
    if (i < t.size() && (t[i] == 'e' || t[i] == 'E')) {
      ++i;
      const bool neg = t[i] == '-';
      if (t[i] == '+' || t[i] == '-') ++i;
      for (; i < t.size(); ++i) ex = std::min<int64_t>(ex * 10 + (t[i] - '0'), int64_t(1) << 40);
      if (neg) ex = -ex;
    }
    return int_len - first_nz - 1 + ex;
  }
};

Value parse(const std::string& text) { return Parser(text).document(); }

// ---- writer ------------------------------------------------------------------------------------------

std::string format_number(double d) {
  SB_CHECK(std::isfinite(d), "[json] cannot write the non-finite number {}", d);
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), d);  // shortest round-trip form
  return std::string(buf, r.ptr);
}

std::string quote(const std::string& s) {
  std::string out;
  out.reserve(s.size() + 2);
  out += '"';
  for (unsigned char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20)
          out += fmt::format("\\u{:04x}", c);
        else
          out += static_cast<char>(c);
    }
  }
  out += '"';
  return out;
}

namespace {

void write(std::string& out, const Value& v, int indent, int level) {
  const auto newline = [&](int lvl) {
    out += '\n';
    out.append(static_cast<size_t>(indent) * lvl, ' ');
  };
  switch (v.type()) {
    case Type::null:
      out += "null";
      return;
    case Type::boolean:
      out += v.as_bool() ? "true" : "false";
      return;
    case Type::number:
      out += v.number_text();
      return;
    case Type::string:
      out += quote(v.as_string());
      return;
    case Type::array: {
      const auto& a = v.as_array();
      if (a.empty()) {
        out += "[]";
        return;
      }
      bool flat = indent < 0;
      if (!flat) {
        flat = true;
        for (const auto& x : a) flat = flat && x.is_number();
      }
      out += '[';
      for (size_t i = 0; i < a.size(); ++i) {
        if (i) out += indent >= 0 && flat ? ", " : ",";
        if (!flat) newline(level + 1);
        write(out, a[i], indent, level + 1);
      }
      if (!flat) newline(level);
      out += ']';
      return;
    }
    case Type::object: {
      const auto& o = v.as_object();
      if (o.empty()) {
        out += "{}";
        return;
      }
      out += '{';
      for (size_t i = 0; i < o.size(); ++i) {
        if (i) out += ',';
        if (indent >= 0) newline(level + 1);
        out += quote(o[i].first);
        out += indent >= 0 ? ": " : ":";
        write(out, o[i].second, indent, level + 1);
      }
      if (indent >= 0) newline(level);
      out += '}';
      return;
    }
  }
}

}  // namespace

std::string dump(const Value& v, int indent) {
  std::string out;
  write(out, v, indent, 0);
  return out;
}

}  // namespace sb::io::json
