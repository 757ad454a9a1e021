// The strict JSON reader and writer (io/json.h): every value kind, escapes and surrogate pairs, the
// strictness rules with line/column in the error, positions of parsed values, number edge cases, the
// writer's forms and read-back, and a fuzz test (mutated documents give a value or an sb::Error, never a
// crash or a hang).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <string>

#include "base/check.h"
#include "io/json.h"

using namespace sb;

namespace {

std::string parse_error(const std::string& text) {
  try {
    io::json::parse(text);
  } catch (const sb::Error& e) {
    return e.message();
  }
  return "no error";
}

}  // namespace

TEST_CASE("json: values, nesting and access", "[model]") {
  const auto v = io::json::parse(R"( {"a": [1, -2.5, 3e2, true, false, null], "b": {"c": "x"}, "e": {}, "f": []} )");
  REQUIRE(v.is_object());
  CHECK(v.size() == 4);
  const auto& a = v.at("a");
  REQUIRE(a.size() == 6);
  CHECK(a[0].as_int() == 1);
  CHECK(a[1].as_number() == -2.5);
  CHECK(a[2].as_number() == 300.0);
  CHECK(a[2].is_integer());
  CHECK(a[2].as_int() == 300);
  CHECK(a[2].number_text() == "3e2");
  CHECK_FALSE(a[1].is_integer());
  CHECK(a[3].as_bool());
  CHECK_FALSE(a[4].as_bool());
  CHECK(a[5].is_null());
  CHECK(v.at("b").at("c").as_string() == "x");
  CHECK(v.at("e").is_object());
  CHECK(v.at("e").size() == 0);
  CHECK(v.at("f").size() == 0);
  CHECK(v.find("zz") == nullptr);
  CHECK(io::json::parse("7").as_int() == 7);
  CHECK(io::json::parse("\"s\"").as_string() == "s");
  // Exact integers beyond 2^53 read from the text.
  CHECK(io::json::parse("9007199254740993").as_int() == 9007199254740993LL);
  CHECK(io::json::parse("-9223372036854775808").as_int() == INT64_MIN);
  CHECK_FALSE(io::json::parse("9223372036854775808").is_integer());
  CHECK(io::json::parse("18446744073709551615").as_uint64() == UINT64_MAX);
  CHECK(io::json::parse("2e3").as_uint64() == 2000);
  CHECK_THROWS_AS(io::json::parse("-1").as_uint64(), sb::Error);
  CHECK_THROWS_AS(io::json::parse("18446744073709551616").as_uint64(), sb::Error);
  CHECK_THROWS_AS(io::json::parse("1.5").as_int(), sb::Error);
  // Integers of every type build exactly.
  CHECK(io::json::dump(io::json::Value(UINT64_MAX)) == "18446744073709551615");
  CHECK(io::json::dump(io::json::Value(size_t(7))) == "7");
  CHECK(io::json::dump(io::json::Value(-3)) == "-3");
  CHECK(io::json::Value(UINT64_MAX).as_uint64() == UINT64_MAX);
  CHECK(io::json::dump(io::json::Value(2.5f)) == "2.5");
}

TEST_CASE("json: positions of values and wrong-type errors", "[model]") {
  const auto v = io::json::parse("{\n  \"a\": [1,\n        \"two\"]\n}");
  CHECK(v.line() == 1);
  CHECK(v.column() == 1);
  const auto& two = v.at("a")[1];
  CHECK(two.line() == 3);
  CHECK(two.column() == 9);
  try {
    two.as_number();
    FAIL("no error");
  } catch (const sb::Error& e) {
    CHECK_THAT(e.message(), Catch::Contains("line 3, column 9") && Catch::Contains("expected a number"));
  }
  CHECK_THROWS_AS(v.at("nope"), sb::Error);
  CHECK_THROWS_AS(v.at("a")[5], sb::Error);
  // Columns count characters, not bytes.
  const auto u = io::json::parse("[\"\xC3\xA9\xC3\xA9\", 5]");
  CHECK(u[1].column() == 8);
}

TEST_CASE("json: strings, escapes and UTF-8", "[model]") {
  CHECK(io::json::parse(R"("a\"b\\c\/d\b\f\n\r\t")").as_string() == "a\"b\\c/d\b\f\n\r\t");
  CHECK(io::json::parse(R"("\u00e9\u20AC")").as_string() == "\xC3\xA9\xE2\x82\xAC");
  CHECK(io::json::parse(R"("\ud83d\ude00")").as_string() == "\xF0\x9F\x98\x80");
  CHECK(io::json::parse("\"\xF0\x9F\x98\x80 ok\"").as_string() == "\xF0\x9F\x98\x80 ok");
  CHECK(io::json::parse(R"("\u0000")").as_string() == std::string(1, '\0'));
  CHECK_THAT(parse_error(R"("\ude00")"), Catch::Contains("lone low surrogate"));
  CHECK_THAT(parse_error(R"("\ud83d x")"), Catch::Contains("high surrogate"));
  CHECK_THAT(parse_error(R"("\ud83d\u0041")"), Catch::Contains("high surrogate"));
  CHECK_THAT(parse_error(R"("\x")"), Catch::Contains("invalid escape"));
  CHECK_THAT(parse_error(R"("\u12G4")"), Catch::Contains("hex digits"));
  CHECK_THAT(parse_error("\"a\nb\""), Catch::Contains("control character"));
  CHECK_THAT(parse_error("\"abc"), Catch::Contains("unterminated string"));
  CHECK_THAT(parse_error("\"\xC3\""), Catch::Contains("UTF-8"));
  CHECK_THAT(parse_error("\"\xC0\xAF\""), Catch::Contains("UTF-8"));      // overlong
  CHECK_THAT(parse_error("\"\xED\xA0\x80\""), Catch::Contains("UTF-8"));  // encoded surrogate
  CHECK_THAT(parse_error("\"\xFF\""), Catch::Contains("UTF-8"));
  CHECK_THAT(parse_error("\"\xE2\x82\""), Catch::Contains("UTF-8"));
}

TEST_CASE("json: numbers", "[model]") {
  CHECK(io::json::parse("0").as_number() == 0.0);
  CHECK(std::signbit(io::json::parse("-0").as_number()));
  CHECK(io::json::parse("1.5E+3").as_number() == 1500.0);
  CHECK(io::json::parse("1e-400").as_number() == 0.0);  // underflow reads as zero
  CHECK(io::json::parse("0.1").as_number() == 0.1);
  CHECK_THAT(parse_error("1e400"), Catch::Contains("out of range"));
  CHECK_THAT(parse_error("-1e309"), Catch::Contains("out of range"));
  CHECK_THAT(parse_error("01"), Catch::Contains("leading zeros"));
  CHECK_THAT(parse_error("1."), Catch::Contains("after '.'"));
  CHECK_THAT(parse_error(".5"), Catch::Contains("expected a value"));
  CHECK_THAT(parse_error("+1"), Catch::Contains("expected a value"));
  CHECK_THAT(parse_error("1e"), Catch::Contains("exponent"));
  CHECK_THAT(parse_error("-"), Catch::Contains("expected a digit"));
  CHECK_THAT(parse_error("NaN"), Catch::Contains("expected a value"));
  CHECK_THAT(parse_error("Infinity"), Catch::Contains("expected a value"));
}

TEST_CASE("json: strictness errors carry line and column", "[model]") {
  CHECK_THAT(parse_error(""), Catch::Contains("line 1, column 1: empty document"));
  CHECK_THAT(parse_error("  \n "), Catch::Contains("empty document"));
  CHECK_THAT(parse_error("[1,]"), Catch::Contains("line 1, column 4: trailing comma"));
  CHECK_THAT(parse_error("{\"a\":1,}"), Catch::Contains("trailing comma"));
  CHECK_THAT(parse_error("{\"a\":1,\n \"a\":2}"), Catch::Contains("line 2, column 2: duplicate key \"a\""));
  CHECK_THAT(parse_error("[1 2]"), Catch::Contains("line 1, column 4: expected ',' or ']'"));
  CHECK_THAT(parse_error("{\"a\" 1}"), Catch::Contains("expected ':'"));
  CHECK_THAT(parse_error("{a:1}"), Catch::Contains("expected a string key"));
  CHECK_THAT(parse_error("{\"a\":1"), Catch::Contains("expected ',' or '}'"));
  CHECK_THAT(parse_error("[1] [2]"), Catch::Contains("line 1, column 5: unexpected '['"));
  CHECK_THAT(parse_error("// c\n1"), Catch::Contains("expected a value"));
  CHECK_THAT(parse_error("tru"), Catch::Contains("invalid literal"));
  CHECK_THAT(parse_error("nulls"), Catch::Contains("unexpected 's'"));
  CHECK_THAT(parse_error("[\n\n   x]"), Catch::Contains("line 3, column 4"));
  CHECK_THAT(parse_error(std::string(300, '[') + std::string(300, ']')), Catch::Contains("nesting deeper"));
  CHECK_NOTHROW(io::json::parse(std::string(200, '[') + std::string(200, ']')));
}

TEST_CASE("json: writer forms and read-back", "[model]") {
  io::json::Value v = io::json::Value::object();
  v.set("name", "walk \"fast\"\n");
  v.set("k", 2);
  v.set("x", 0.1);
  v.set("big", int64_t(1) << 60);
  v.set("ok", true);
  v.set("none", nullptr);
  io::json::Value& arr = v.set("rows", io::json::Value::array());
  arr.push(io::json::Value::array({io::json::Value(0.25), io::json::Value(0.75)}));
  arr.push(io::json::Value::array());
  v.set("k", 3);  // replaces, keeps its place
  CHECK(io::json::dump(v) ==
        R"({"name":"walk \"fast\"\n","k":3,"x":0.1,"big":1152921504606846976,"ok":true,"none":null,)"
        R"("rows":[[0.25,0.75],[]]})");
  const std::string pretty = io::json::dump(v, 2);
  CHECK_THAT(pretty, Catch::Contains("\n  \"rows\": [\n    [0.25, 0.75],\n    []\n  ]\n}"));
  CHECK(io::json::parse(pretty) == v);
  CHECK(io::json::parse(io::json::dump(v)) == v);
  CHECK(io::json::parse(io::json::dump(v)).at("big").as_int() == int64_t(1) << 60);
  CHECK(io::json::format_number(1e-7) == "1e-07");
  CHECK(io::json::format_number(3.0) == "3");
  CHECK(io::json::format_number(0.1 + 0.2) == "0.30000000000000004");
  CHECK_THROWS_AS(io::json::format_number(NAN), sb::Error);
  CHECK_THROWS_AS(io::json::Value(INFINITY), sb::Error);
  CHECK(io::json::quote(std::string("a\x01") + "\xC3\xA9") == "\"a\\u0001\xC3\xA9\"");
  CHECK(io::json::dump(io::json::Value::object()) == "{}");
  CHECK(io::json::dump(io::json::Value::object(), 2) == "{}");
}

TEST_CASE("json: fuzz, mutated documents never crash", "[model]") {
  const std::string seeds[] = {
      R"({"segments": [{"motion": 0, "frames": 60}, {"ramp": 15}, {"motion": "run", "seconds": 2.5}]})",
      R"({"weights": [[1, 0], [0.5, 0.5], [0, 1e-3]], "s": "\u00e9\ud83d\ude00", "t": [true, false, null]})",
      R"([[[]], {}, -0.0e+1, "a\\b\"c", 123456789012345678901234567890])"};
  const std::string alphabet = "{}[]\",:0123456789.eE+-\\u truefalsn\n\t\xC3\xA9\xFF";
  std::mt19937 rng(20240);
  int parsed = 0, errors = 0;
  for (int iter = 0; iter < 1500; ++iter) {
    std::string s = seeds[iter % 3];
    const int edits = 1 + static_cast<int>(rng() % 6);
    for (int e = 0; e < edits; ++e) {
      const size_t pos = s.empty() ? 0 : rng() % s.size();
      const char c = alphabet[rng() % alphabet.size()];
      switch (rng() % 4) {
        case 0:
          if (!s.empty()) s[pos] = c;
          break;
        case 1:
          s.insert(s.begin() + static_cast<long>(pos), c);
          break;
        case 2:
          if (!s.empty()) s.erase(pos, 1 + rng() % 4);
          break;
        default:
          s = s.substr(0, pos);
          break;  // truncation
      }
    }
    try {
      const auto v = io::json::parse(s);
      // Whatever parses must write and read back to the same value.
      CHECK(io::json::parse(io::json::dump(v)) == v);
      ++parsed;
    } catch (const sb::Error& e) {
      CHECK_THAT(e.message(), Catch::StartsWith("[json] line "));
      ++errors;
    }
  }
  CHECK(parsed > 20);
  CHECK(errors > 500);
}
