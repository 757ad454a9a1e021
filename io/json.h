// A strict JSON reader and writer (RFC 8259) for id-map files, sidecars, option dumps and model entries.
// Reading goes through nlohmann-json (Debian's nlohmann-json3-dev; io/json.cpp says what is added to it):
// exactly one value, no comments, no trailing commas, no duplicate keys, no NaN/Infinity, numbers that
// overflow double are errors, strings must be valid UTF-8 with \uXXXX escapes (surrogate pairs joined),
// nesting at most 256 deep. Every error says "[json] line L, column C: ..." and every parsed value
// remembers where it started, so callers can point at a bad field. Writing: compact or indented text,
// object keys in insertion order, numbers in the shortest form that reads back to the same double.
// Checked by tests/io/test_json.cpp.
#pragma once
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace sb::io::json {

enum class Type { null, boolean, number, string, array, object };
const char* type_name(Type t);

class Value {
 public:
  using Array = std::vector<Value>;
  using Member = std::pair<std::string, Value>;
  using Object = std::vector<Member>;  // insertion order kept (written back in the same order)

  Value() = default;  // null
  Value(std::nullptr_t) {}
  Value(bool b) : type_(Type::boolean), bool_(b) {}
  Value(double d);  // non-finite values are an error (JSON has none)
  // Any integer type (int, int64_t, size_t, uint64_t seeds): written exactly, read back exactly by as_int()
  // or as_uint64() even beyond 2^53 (the double view rounds).
  template <class T, std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool>, int> = 0>
  Value(T v) : type_(Type::number), num_(static_cast<double>(v)), str_(std::to_string(v)) {}
  Value(const char* s) : type_(Type::string), str_(s) {}
  Value(std::string s) : type_(Type::string), str_(std::move(s)) {}
  static Value array(Array items = {});
  static Value object(Object members = {});

  Type type() const { return type_; }
  bool is_null() const { return type_ == Type::null; }
  bool is_bool() const { return type_ == Type::boolean; }
  bool is_number() const { return type_ == Type::number; }
  bool is_string() const { return type_ == Type::string; }
  bool is_array() const { return type_ == Type::array; }
  bool is_object() const { return type_ == Type::object; }
  // A number with no fractional part that fits int64 (1, -3, 2.0, 1e3).
  bool is_integer() const;

  // Typed access; the wrong type is an sb::Error naming the expected and actual types and the position.
  bool as_bool() const;
  double as_number() const;
  int64_t as_int() const;      // is_integer() required
  uint64_t as_uint64() const;  // a non-negative integer up to 2^64 - 1 (seeds, hashes)
  const std::string& as_string() const;
  const Array& as_array() const;
  const Object& as_object() const;
  // The number as written in the source ("1.5", "-0", "2e3"); for numbers built in code, the writer's form.
  const std::string& number_text() const { return str_; }

  size_t size() const;  // array or object
  const Value& operator[](size_t i) const;
  // Object member lookup: nullptr when absent. at() throws naming the missing key.
  const Value* find(const std::string& key) const;
  const Value& at(const std::string& key) const;

  // Building.
  Value& push(Value v);                         // array append; returns the new element
  Value& set(const std::string& key, Value v);  // object: replace or append

  // Source position (1-based) of the value's first character; 0 for values built in code.
  int line() const { return line_; }
  int column() const { return column_; }
  // "line L, column C" (or "value built in code").
  std::string where() const;

  bool operator==(const Value& o) const;  // structural; numbers by value, object member order ignored
  bool operator!=(const Value& o) const { return !(*this == o); }

 private:
  friend class Parser;
  Type type_ = Type::null;
  bool bool_ = false;
  double num_ = 0.0;
  std::string str_;  // string value, or a number's text
  Array arr_;
  Object obj_;
  int line_ = 0, column_ = 0;
};

// Parses one JSON document; throws sb::Error("[json] line L, column C: ...").
Value parse(const std::string& text);

// Writes v. indent < 0: compact ({"a":1,"b":[1,2]}); indent >= 0: one member per line, that many spaces
// per level, ": " after keys; empty arrays and objects stay "[]" / "{}". Arrays of numbers only are kept on
// one line when indenting (weight rows, offsets), which keeps sidecars readable.
std::string dump(const Value& v, int indent = -1);
// A JSON string literal for s (quotes included; control characters, '"' and '\\' escaped; UTF-8 kept).
std::string quote(const std::string& s);
// The shortest decimal text that reads back to d exactly ("0.1", "1e-07", "3"); non-finite is an error.
std::string format_number(double d);

}  // namespace sb::io::json
