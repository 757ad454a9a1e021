// The shared text helpers (base/text.h): ASCII-only lower case, trimming with the default and a given
// set of characters, and a path's last component.
#include <catch2/catch.hpp>

#include "base/text.h"

using namespace sb;

TEST_CASE("text: lower changes A-Z only", "[base]") {
  CHECK(text::lower("LeftToeBase_01") == "lefttoebase_01");
  CHECK(text::lower("") == "");
  CHECK(text::lower("\xC3\x84rm") == "\xC3\x84rm");  // UTF-8 bytes untouched
}

TEST_CASE("text: trim strips the given characters at both ends only", "[base]") {
  CHECK(text::trim("  a b \t\r\n") == "a b");
  CHECK(text::trim(" \t\n ") == "");
  CHECK(text::trim("") == "");
  CHECK(text::trim(" x\n", " \t") == "x\n");  // option values trim space and tab only
  CHECK(text::trim("x") == "x");
}

TEST_CASE("text: base_name is the last path component", "[base]") {
  CHECK(text::base_name("dir/sub/a.bvh") == "a.bvh");
  CHECK(text::base_name("a.bvh") == "a.bvh");
  CHECK(text::base_name("dir/") == "");
  CHECK(text::base_name("/a") == "a");
}

TEST_CASE("text::base64 gives RFC 4648's test vectors, padding and all bytes included", "[text]") {
  CHECK(sb::text::base64("") == "");
  CHECK(sb::text::base64("f") == "Zg==");
  CHECK(sb::text::base64("fo") == "Zm8=");
  CHECK(sb::text::base64("foo") == "Zm9v");
  CHECK(sb::text::base64("foob") == "Zm9vYg==");
  CHECK(sb::text::base64("fooba") == "Zm9vYmE=");
  CHECK(sb::text::base64("foobar") == "Zm9vYmFy");
  CHECK(sb::text::base64(std::string("\xff\xfe\x00", 3)) == "//4A");
}

TEST_CASE("text::base64_decode inverts text::base64 and refuses other characters", "[text]") {
  std::string out;
  for (const std::string& in :
       {std::string(""), std::string("f"), std::string("fo"), std::string("foobar"), std::string("\xff\xfe\x00", 3)}) {
    REQUIRE(sb::text::base64_decode(sb::text::base64(in), 0, out));
    CHECK(out == in);
  }
  REQUIRE(sb::text::base64_decode("xx,Zm9vYg", 3, out));  // from an offset, padding left out
  CHECK(out == "foob");
  CHECK_FALSE(sb::text::base64_decode("Zm9v@", 0, out));
  CHECK_FALSE(sb::text::base64_decode("Zg==Zg", 0, out));
}

TEST_CASE("text::percent_decoded decodes %XX and keeps a lone percent", "[text]") {
  CHECK(sb::text::percent_decoded("my%20clip.bin") == "my clip.bin");
  CHECK(sb::text::percent_decoded("a%2fb%2Fc") == "a/b/c");
  CHECK(sb::text::percent_decoded("100%") == "100%");
  CHECK(sb::text::percent_decoded("%zz%4") == "%zz%4");
}
