// The JSON reader and writer (io/json.h). Reading is nlohmann-json's SAX parser (Debian's
// nlohmann-json3-dev): it does the grammar, the escapes and the UTF-8 validation, without recursion, so a
// hostile "[[[[..." cannot overflow the stack. This file builds Values from its events and adds what the
// library does not do: the depth limit, duplicate keys refused, the position of every value, a NUL byte
// or a byte-order mark refused (the library takes the first for the end of input and skips the second),
// and the "[json] line L, column C: ..." errors (columns count UTF-8 characters, not bytes), worded as they
// were before the library. Numbers keep their source text and are converted with std::from_chars
// (locale-independent, exact integers read from the text). Writing is this file's own: the sidecars' and
// model files' layout (flat number rows, shortest round-trip numbers) stays byte for byte.
// Checked by tests/io/test_json.cpp (including a fuzz test) and the model-file fuzz and crafted-file tests.
#include "io/json.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <unordered_set>

#include "base/check.h"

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

namespace {
bool is_ws(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }
bool ends_with(const std::string& s, const std::string& p) {
  return s.size() >= p.size() && s.compare(s.size() - p.size(), p.size(), p) == 0;
}
}  // namespace

// nlohmann-json's SAX handler (the member names are its interface). Values are built on a stack of the
// open containers; each event's token is found again in the text after the previous one (skipping
// whitespace and the ',' or ':' the library consumed without an event), which gives its position.
class Parser {
 public:
  explicit Parser(const std::string& text) : s_(text) {}

  Value document() {
    const size_t first = skip_ws(0);
    if (first == s_.size()) fail(first, "empty document");
    if (static_cast<unsigned char>(s_[0]) == 0xEF) fail(0, "expected a value, got byte 0xef");  // a UTF-8 BOM
    nlohmann::json::sax_parse(s_.begin(), s_.end(), this, nlohmann::json::input_format_t::json, /*strict=*/true,
                              /*ignore_comments=*/false);
    // The library stops at a NUL byte as at the end of the input: whatever is left is still an error.
    const size_t rest = skip_ws(end_);
    if (rest < s_.size()) fail(rest, "unexpected {} after the document's value", describe(rest));
    return std::move(root_);
  }

  bool null() { return scalar(Value(), 4); }
  bool boolean(bool b) { return scalar(Value(b), b ? 4 : 5); }
  bool number_integer(nlohmann::json::number_integer_t) { return number(); }
  bool number_unsigned(nlohmann::json::number_unsigned_t) { return number(); }
  bool number_float(nlohmann::json::number_float_t, const std::string&) { return number(); }
  bool string(std::string& s) {
    Value v;
    v.type_ = Type::string;
    v.str_ = std::move(s);
    const size_t t = token_start();
    end_ = string_end(t);
    place(std::move(v), t);
    return true;
  }
  bool binary(nlohmann::json::binary_t&) { return false; }  // CBOR/MessagePack only; never from JSON text
  bool start_object(size_t) { return open(Value::object()); }
  bool start_array(size_t) { return open(Value::array()); }
  bool end_object() { return close(); }
  bool end_array() { return close(); }
  bool key(std::string& k) {
    const size_t t = token_start();
    end_ = string_end(t);
    // Small objects (nearly all) are scanned; a set is built once an object has 16 members.
    const Value::Object& members = stack_.back()->obj_;
    auto& seen = keys_.back();
    bool duplicate = false;
    if (members.size() < 16) {
      for (const auto& m : members) duplicate = duplicate || m.first == k;
    } else {
      if (seen.empty())
        for (const auto& m : members) seen.insert(m.first);
      duplicate = !seen.insert(k).second;
    }
    if (duplicate) fail(t, "duplicate key {}", quote(k));
    key_ = std::move(k);
    last_ = Last::key;
    last_number_ = false;
    return true;
  }
  bool parse_error(size_t position, const std::string&, const nlohmann::json::exception& e);

 private:
  static constexpr int kMaxDepth = 256;
  enum class Last { none, open, key, value };  // the previous event
  const std::string& s_;
  size_t end_ = 0;  // byte after the previous event's token
  Last last_ = Last::none;
  bool last_number_ = false;
  Value root_;
  std::vector<Value*> stack_;                          // open containers; each is the last element of the one below
  std::vector<std::unordered_set<std::string>> keys_;  // per open object, once it is large
  std::string key_;
  size_t at_ = 0;  // position cursor: values arrive in text order
  int line_ = 1, col_ = 1;

  template <class... A>
  [[noreturn]] void fail(size_t at, const char* fmt_str, A&&... args) {
    int line = 1, col = 1;
    locate(at, line, col);
    SB_FAIL("[json] line {}, column {}: {}", line, col, fmt::format(fmt::runtime(fmt_str), std::forward<A>(args)...));
  }
  // Line and column of byte i (i >= the previous call's, except for errors, which start over).
  void locate(size_t i, int& line, int& col) {
    if (i < at_) at_ = 0, line_ = 1, col_ = 1;
    for (; at_ < i && at_ < s_.size(); ++at_) {
      const unsigned char c = static_cast<unsigned char>(s_[at_]);
      if (c == '\n') {
        ++line_;
        col_ = 1;
      } else if ((c & 0xC0) != 0x80) {  // UTF-8 continuation bytes do not start a new column
        ++col_;
      }
    }
    line = line_;
    col = col_;
  }
  std::string describe(size_t i) const {
    if (i >= s_.size()) return "end of input";
    const unsigned char c = static_cast<unsigned char>(s_[i]);
    if (c < 0x20 || c >= 0x7F) return fmt::format("byte 0x{:02x}", c);
    return fmt::format("'{}'", static_cast<char>(c));
  }
  unsigned byte(size_t i) const { return i < s_.size() ? static_cast<unsigned char>(s_[i]) : 0u; }
  size_t skip_ws(size_t i) const {
    while (i < s_.size() && is_ws(s_[i])) ++i;
    return i;
  }
  // Where the token of the current event starts (valid text: a value or key never starts with ',' or ':').
  size_t token_start() const {
    size_t i = skip_ws(end_);
    if (i < s_.size() && (s_[i] == ',' || s_[i] == ':')) i = skip_ws(i + 1);
    return i;
  }
  // The byte after a string token the library accepted (escapes are a backslash and one more byte here).
  size_t string_end(size_t t) const {
    size_t i = t + 1;
    while (i < s_.size() && s_[i] != '"') i += s_[i] == '\\' ? 2 : 1;
    return i + 1;
  }
  // The byte after a number token the library accepted: -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?
  // (it ends "01" after the "0", as the grammar does).
  size_t number_end(size_t i) const {
    const auto digits = [&] {
      while (i < s_.size() && s_[i] >= '0' && s_[i] <= '9') ++i;
    };
    if (i < s_.size() && s_[i] == '-') ++i;
    if (i < s_.size() && s_[i] == '0')
      ++i;
    else
      digits();
    if (i < s_.size() && s_[i] == '.') ++i, digits();
    if (i < s_.size() && (s_[i] == 'e' || s_[i] == 'E')) {
      ++i;
      if (i < s_.size() && (s_[i] == '+' || s_[i] == '-')) ++i;
      digits();
    }
    return i;
  }
  // The 4 hex digits at i as a number (0 when they are not there: only for messages).
  unsigned hex_at(size_t i) const {
    unsigned u = 0;
    if (i + 4 > s_.size()) return 0;
    std::from_chars(s_.data() + i, s_.data() + i + 4, u, 16);
    return u;
  }

  Value& place(Value v, size_t t) {
    if (stack_.size() >= static_cast<size_t>(kMaxDepth)) fail(t, "nesting deeper than {}", kMaxDepth);
    locate(t, v.line_, v.column_);
    last_ = Last::value;
    last_number_ = false;
    if (stack_.empty()) {
      root_ = std::move(v);
      return root_;
    }
    Value& parent = *stack_.back();
    if (parent.type_ == Type::array) {
      parent.arr_.push_back(std::move(v));
      return parent.arr_.back();
    }
    parent.obj_.emplace_back(std::move(key_), std::move(v));
    return parent.obj_.back().second;
  }
  bool scalar(Value v, size_t length) {
    const size_t t = token_start();
    end_ = t + length;
    place(std::move(v), t);
    return true;
  }
  bool open(Value v) {
    const size_t t = token_start();
    end_ = t + 1;
    const bool object = v.type_ == Type::object;
    stack_.push_back(&place(std::move(v), t));
    if (object) keys_.emplace_back();
    last_ = Last::open;
    return true;
  }
  bool close() {
    end_ = skip_ws(end_) + 1;
    if (stack_.back()->type_ == Type::object) keys_.pop_back();
    stack_.pop_back();
    last_ = Last::value;
    last_number_ = false;
    return true;
  }
  bool number() {
    const size_t t = token_start();
    const size_t e = number_end(t);
    end_ = e;
    Value v;
    v.type_ = Type::number;
    v.str_ = s_.substr(t, e - t);
    const char* b = v.str_.data();
    const char* z = b + v.str_.size();
    const auto r = std::from_chars(b, z, v.num_);
    // The library has refused overflow already: out of range is underflow (1e-400), a signed zero.
    if (r.ec == std::errc::result_out_of_range) {
      v.num_ = v.str_[0] == '-' ? -0.0 : 0.0;
    } else if (r.ec != std::errc() || r.ptr != z) {
      fail(e, "cannot read number {}", v.str_);
    }
    if (!std::isfinite(v.num_)) fail(e, "number {} is out of range", v.str_);
    place(std::move(v), t);
    last_number_ = true;
    return true;
  }

  [[noreturn]] void lexer_error(const std::string& why, size_t f);

  // The library stops at the byte f that breaks a UTF-8 character; the message names the character's
  // first byte, as a byte-wise check would: a bad first byte, a truncated character, a bad continuation
  // byte, or an overlong form, surrogate or code point beyond U+10FFFF.
  [[noreturn]] void utf8_error(size_t f) {
    const auto length = [](unsigned b0) { return b0 <= 0xDF ? 1 : b0 <= 0xEF ? 2 : 3; };
    const auto is_lead = [](unsigned b) { return b >= 0xC2 && b <= 0xF4; };
    size_t lead = f;
    if (f > 0) {  // the first byte of the character f is part of, if any
      size_t l = f - 1;
      while (l > 0 && f - l < 3 && (byte(l) & 0xC0) == 0x80) --l;
      if (is_lead(byte(l)) && l + length(byte(l)) >= f) lead = l;
    }
    if (lead == f && f < s_.size() && !is_lead(byte(f))) fail(f, "invalid UTF-8 byte 0x{:02x} in a string", byte(f));
    const size_t n = static_cast<size_t>(length(byte(lead)));
    if (lead + n >= s_.size()) fail(lead, "truncated UTF-8 character in a string");
    for (size_t i = 1; i <= n; ++i)
      if ((byte(lead + i) & 0xC0) != 0x80)
        fail(lead, "invalid UTF-8 continuation byte 0x{:02x} in a string", byte(lead + i));
    fail(lead, "invalid UTF-8 character in a string");
  }
};

// The library's error, reworded: its message names the parser's state ("while parsing array") and, for
// a token it could not read, the lexer's reason; `position` counts the bytes read, the failing one included.
bool Parser::parse_error(size_t position, const std::string&, const nlohmann::json::exception& e) {
  const std::string what = e.what();
  // Where the offending token starts: after the previous token and, where the parser consumed one, the
  // ',' or ':' before it.
  const auto token_at = [&](bool separated) {
    const size_t i = skip_ws(end_);
    return separated && (last_ == Last::key || last_ == Last::value) ? skip_ws(i + 1) : i;
  };
  if (e.id == 406) {  // "number overflow parsing '1e400'", a value: position is the end of the number
    const size_t t = std::min(token_at(true), position);
    fail(position, "number {} is out of range", s_.substr(t, position - t));
  }
  static const char* const kContexts[] = {"object separator", "object key", "object", "array", "value"};
  std::string context, why;
  for (const char* c : kContexts) {
    const std::string mark = std::string("syntax error while parsing ") + c + " - ";
    const size_t at = what.find(mark);
    if (at != std::string::npos) {
      context = c;
      why = what.substr(at + mark.size());
      break;
    }
  }
  const size_t f = position > 0 ? position - 1 : 0;  // the byte the lexer stopped at
  if (context.empty()) fail(f, "cannot read the document: {}", what);
  const bool lexer = !starts_with(why, "unexpected ");  // a token the lexer could not read
  const bool document_end = ends_with(what, "; expected end of input");
  const bool separated = (context == "value" && !document_end) || context == "object key";
  const size_t t = token_at(separated);
  const bool comma = separated && last_ == Last::value && byte(skip_ws(end_)) == ',';
  // "0" followed by a digit: the library reads "01" as two numbers.
  if (last_number_ && t == end_ && t < s_.size() && s_[t] >= '0' && s_[t] <= '9' && !separated)
    fail(t, "leading zeros are not allowed in numbers");
  if (document_end) fail(t, "unexpected {} after the document's value", describe(t));
  if (context == "object separator") fail(t, "expected ':' after a key, got {}", describe(t));
  if (context == "array") fail(t, "expected ',' or ']' in an array, got {}", describe(t));
  if (context == "object") fail(t, "expected ',' or '}}' in an object, got {}", describe(t));
  if (context == "object key") {
    if (lexer && byte(t) == '"') lexer_error(why, f);
    if (comma && byte(t) == '}') fail(t, "trailing comma before '}}'");
    fail(t, "expected a string key, got {}", describe(t));
  }
  // A value was expected.
  if (!lexer) {
    if (comma && byte(t) == ']') fail(t, "trailing comma before ']'");
    fail(t, "expected a value, got {}", describe(t));
  }
  if (starts_with(why, "invalid literal")) {
    const unsigned c = byte(t);
    if (c == 't') fail(f, "invalid literal (expected 'true')");
    if (c == 'f') fail(f, "invalid literal (expected 'false')");
    if (c == 'n') fail(f, "invalid literal (expected 'null')");
    fail(t, "expected a value, got {}", describe(t));
  }
  lexer_error(why, f);
}

// A string or number the lexer refused at byte f.
void Parser::lexer_error(const std::string& why, size_t f) {
  if (starts_with(why, "invalid string: missing closing quote")) fail(f, "unterminated string");
  if (starts_with(why, "invalid string: control character"))
    fail(f, "unescaped control character 0x{:02x} in a string", byte(f));
  if (starts_with(why, "invalid string: ill-formed UTF-8")) utf8_error(f);
  if (starts_with(why, "invalid string: forbidden character after backslash"))
    fail(f, "invalid escape: backslash followed by {}", describe(f));
  if (starts_with(why, "invalid string: '\\u' must be followed by 4 hex digits"))
    fail(f, "expected 4 hex digits after \\u");
  // f is the last hex digit of the low surrogate's escape.
  if (starts_with(why, "invalid string: surrogate U+DC00..U+DFFF"))
    fail(f + 1, "lone low surrogate \\u{:04x}", f >= 3 ? hex_at(f - 3) : 0u);
  if (starts_with(why, "invalid string: surrogate U+D800..U+DBFF")) {
    // f: the byte after "\uD8xx" that is not '\', the one after that '\' that is not 'u', or the last hex
    // digit of a second escape that is no low surrogate.
    if (f >= 6 && byte(f - 1) == '\\') fail(f, "high surrogate \\u{:04x} not followed by a low one", hex_at(f - 5));
    if (f >= 11 && byte(f - 5) == '\\' && byte(f - 4) == 'u')
      fail(f + 1, "high surrogate \\u{:04x} followed by \\u{:04x}", hex_at(f - 9), hex_at(f - 3));
    fail(f, "high surrogate \\u{:04x} not followed by a low one", f >= 4 ? hex_at(f - 4) : 0u);
  }
  if (starts_with(why, "invalid number; expected digit after '-'")) fail(f, "expected a digit, got {}", describe(f));
  if (starts_with(why, "invalid number; expected digit after '.'"))
    fail(f, "expected a digit after '.', got {}", describe(f));
  if (starts_with(why, "invalid number")) fail(f, "expected a digit in the exponent, got {}", describe(f));
  fail(f, "cannot read the document: {}", why);
}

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
