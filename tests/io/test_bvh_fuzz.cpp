// Parser robustness: a few hundred deterministic corruptions of real files (truncation, flipped bytes,
// dropped/duplicated lines, altered Frames: and Frame Time values, broken hierarchy numbers) each give
// an sb::Error naming the file, or a valid finite motion; never another exception, a crash, a hang or an
// allocation beyond the file's size. Plus hand-made pathological inputs. Bounded: ~300 cases, a few seconds.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>

#include "base/check.h"
#include "io/bvh.h"
#include "io/clip.h"
#include "io/contacts.h"
#include "io/features.h"
#include "support/data.h"

using namespace sb::io;

namespace {

std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> out;
  size_t b = 0;
  while (b <= s.size()) {
    const size_t e = s.find('\n', b);
    if (e == std::string::npos) {
      out.push_back(s.substr(b));
      break;
    }
    out.push_back(s.substr(b, e - b + 1));
    b = e + 1;
  }
  return out;
}

std::string join(const std::vector<std::string>& l) {
  std::string s;
  for (const auto& x : l) s += x;
  return s;
}

// Replaces the value after `key` (e.g. "Frames:") with `value`.
std::string replace_after(const std::string& s, const std::string& key, const std::string& value) {
  const size_t k = s.find(key);
  if (k == std::string::npos) return s;
  size_t b = k + key.size();
  while (b < s.size() && (s[b] == ' ' || s[b] == '\t')) ++b;
  size_t e = b;
  while (e < s.size() && s[e] != '\n' && s[e] != '\r') ++e;
  return s.substr(0, b) + value + s.substr(e);
}

struct Rng {
  std::mt19937_64 g;
  explicit Rng(uint64_t seed) : g(seed) {}
  size_t below(size_t n) { return n ? static_cast<size_t>(g() % n) : 0; }  // portable (no std distributions)
};

std::string mutate(const std::string& s, int kind, Rng& r) {
  const auto pick = [&](std::initializer_list<const char*> xs) { return *(xs.begin() + r.below(xs.size())); };
  switch (kind) {
    case 0:  // truncated
      return s.substr(0, r.below(s.size()));
    case 1: {  // bytes flipped
      std::string t = s;
      const size_t n = 1 + r.below(8);
      for (size_t i = 0; i < n; ++i) t[r.below(t.size())] = static_cast<char>(r.below(256));
      return t;
    }
    case 2: {  // lines dropped
      auto l = split_lines(s);
      const size_t n = 1 + r.below(5);
      for (size_t i = 0; i < n && l.size() > 1; ++i) l.erase(l.begin() + r.below(l.size()));
      return join(l);
    }
    case 3:  // header frame count changed
      return replace_after(
          s, "Frames:",
          pick({"0", "1", "2", "99999999", "2147483647", "-3", "1.5", "abc", "1e12", "", "17", "100000", "3"}));
    case 4:  // frame time changed
      return replace_after(s, "Frame Time:",
                           pick({"0", "-0.0333", "nan", "inf", "1e-5", "0.0001", "0.9999", "1", "2", "0.01", "abc",
                                 "1e400", ".0083333", "0.029", ""}));
    case 5: {  // lines duplicated or garbage inserted
      auto l = split_lines(s);
      const size_t at = r.below(l.size());
      if (r.below(2))
        l.insert(l.begin() + at, l[r.below(l.size())]);
      else
        l.insert(l.begin() + at, pick({"}\n", "{\n", "JOINT x\n", "CHANNELS 99999999\n", "1 2 3\n", "\n", "End Site\n",
                                       "MOTION\n", "OFFSET 1e308 1e308 1e308\n"}));
      return join(l);
    }
    default: {  // a number in the hierarchy replaced
      std::string t = s;
      const size_t m = t.find("MOTION");
      const size_t lim = m == std::string::npos ? t.size() : m;
      for (int tries = 0; tries < 20; ++tries) {
        const size_t p = r.below(lim);
        if (p < t.size() && std::isdigit(static_cast<unsigned char>(t[p]))) {
          size_t e = p;
          while (e < t.size() && (std::isdigit(static_cast<unsigned char>(t[e])) || t[e] == '.')) ++e;
          return t.substr(0, p) + pick({"7", "99999999", "1e300", "-1", "nan", "0", "6"}) + t.substr(e);
        }
      }
      return t;
    }
  }
}

// Loads a (possibly corrupted) text all the way to features; returns false on an sb::Error.
bool load_all(const std::string& text, bool strict, std::string* err) {
  try {
    BvhReadOptions ro;
    ro.strict = strict;
    const BvhData b = parse_bvh(text, "fuzz.bvh", ro);
    REQUIRE(b.frames >= 1);
    REQUIRE(b.values.size() == static_cast<size_t>(b.frames) * b.skeleton.num_channels);
    REQUIRE(b.values.size() <= text.size());  // never more values than bytes: nothing sized from the header
    REQUIRE(std::all_of(b.values.begin(), b.values.end(), [](double v) { return std::isfinite(v); }));
    const Clip c = clip_from_bvh(b);
    REQUIRE(c.motion.frames >= 1);
    REQUIRE(c.motion.frames <= 30 * b.frames + 1);
    REQUIRE(std::isfinite(c.unit_scale));
    const Eigen::MatrixXd F = encode_features(c.skeleton, c.motion, contact_labels(c.skeleton, c.motion));
    REQUIRE(F.allFinite());
    return true;
  } catch (const sb::Error& e) {
    *err = e.message();
    return false;
  }
}

}  // namespace

TEST_CASE("bvh fuzz: corrupted copies of real files give an error or a valid finite motion", "[io]") {
  SB_REQUIRE_DATA(dir);
  const char* files[] = {"deep-motion-editing/xia_test/angry_13_000.bvh", "bandai-namco-1/dataset-1_run_happy_001.bvh",
                         "ganimator-pr17/Walking/walking.bvh", "deep-motion-editing/blender_rendering/example.bvh",
                         "ganimator-pr17/Eight/08_01_trimmed.bvh"};
  Rng rng(20261213);
  int errors = 0, loaded = 0;
  for (const char* f : files) {
    const std::string text = slurp(dir + "/" + f);
    REQUIRE(!text.empty());
    for (int i = 0; i < 60; ++i) {
      const int kind = i % 7;
      const std::string bad = mutate(text, kind, rng);
      INFO(f << " case " << i << " kind " << kind);
      for (bool strict : {true, false}) {
        std::string err;
        try {
          if (load_all(bad, strict, &err)) {
            ++loaded;
          } else {
            ++errors;
            CHECK_THAT(err, Catch::StartsWith("["));
            if (err.rfind("[bvh]", 0) == 0) CHECK_THAT(err, Catch::Contains("fuzz.bvh"));
          }
        } catch (const std::exception& e) {
          FAIL("non-sb::Error exception: " << e.what());
        }
      }
    }
  }
  // both outcomes occur: the corruptions are neither all harmless nor all fatal
  CHECK(errors > 50);
  CHECK(loaded > 50);
}

TEST_CASE("bvh fuzz: pathological inputs", "[io]") {
  const std::string head =
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation "
      "Xrotation\n"
      " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\n";
  std::string err;
  // a huge header count with one data line: strict error naming both counts, lenient loads 1 frame
  const std::string huge = head + "Frames: 99999999\nFrame Time: 0.0333333\n0 90 0 0 0 0\n";
  CHECK_THROWS_WITH(parse_bvh(huge, "huge.bvh"),
                    Catch::Contains("huge.bvh:12") && Catch::Contains("99999999") && Catch::Contains("1 data lines"));
  BvhReadOptions len;
  len.strict = false;
  const BvhData b = parse_bvh(huge, "huge.bvh", len);
  CHECK(b.frames == 1);
  CHECK(b.values.capacity() < 1000);
  // errors name the line and the problem
  CHECK_THROWS_WITH(parse_bvh(head + "Frames: 1\nFrame Time: 0.0333333\n0 90 0 0 nan 0\n", "a.bvh"),
                    Catch::Contains("a.bvh:14") && Catch::Contains("not finite"));
  CHECK_THROWS_WITH(parse_bvh(head + "Frames: 1\nFrame Time: 0.0333333\n0 90 0 0 x 0\n", "a.bvh"),
                    Catch::Contains("expected a number, got 'x'"));
  CHECK_THROWS_WITH(parse_bvh(head + "Frames: 2\nFrame Time: 0.0333333\n0 90 0 0 0 0\n0 90 0 0 0\n", "a.bvh"),
                    Catch::Contains("a.bvh:15") && Catch::Contains("expected 6 values, got 5"));
  CHECK_THROWS_WITH(parse_bvh(head + "Frames: 1\nFrame Time: 0\n0 90 0 0 0 0\n", "a.bvh"),
                    Catch::Contains("outside [1e-4 s, 1 s]"));
  CHECK_THROWS_WITH(parse_bvh(head + "Frames: 1\nFrame Time: inf\n0 90 0 0 0 0\n", "a.bvh"),
                    Catch::Contains("not finite"));
  CHECK_THROWS_WITH(parse_bvh(head, "a.bvh"), Catch::Contains("expected 'Frames:'"));
  CHECK_THROWS_WITH(parse_bvh(head.substr(0, head.find("MOTION")), "a.bvh"), Catch::Contains("missing MOTION"));
  CHECK_THROWS_WITH(parse_bvh("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 7 Xposition\n}\n", "a.bvh"),
                    Catch::Contains("a.bvh:5") && Catch::Contains("CHANNELS count must be 0..6"));
  // CRLF, tabs, leading-dot numbers, exponents and '+' signs all parse
  const BvhData ok = parse_bvh(
      "HIERARCHY\r\nROOT Hips\r\n{\r\n\tOFFSET\t0 0 0\r\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation "
      "Yrotation "
      "Xrotation\r\n\tEnd Site\r\n\t{\r\n\t\tOFFSET 0 1 0\r\n\t}\r\n}\r\nMOTION\r\nFrames:\t2\r\nFrame "
      "Time:\t.0083333\r\n"
      ".5 1e2 -2.5E-1 +3 0 0\r\n-.5 90 0 0 0 0\r\n\r\n",
      "crlf.bvh");
  CHECK(ok.frames == 2);
  CHECK(ok.values[0] == 0.5);
  CHECK(ok.values[1] == 100.0);
  CHECK(ok.values[2] == -0.25);
  CHECK(ok.values[3] == 3.0);
  CHECK(ok.frame_time == Approx(0.0083333));
  // a truncated last line: strict error, lenient drops it (and then the count disagrees: warned)
  const std::string trunc = head + "Frames: 2\nFrame Time: 0.0333333\n0 90 0 0 0 0\n0 90 0";
  CHECK_THROWS_WITH(parse_bvh(trunc, "t.bvh"), Catch::Contains("truncated"));
  CHECK(parse_bvh(trunc, "t.bvh", len).frames == 1);
  // a chain at the depth bound (256) parses, loads and writes; one level more is an error naming the
  // line, and so is an 8 MB file nested 100 000 deep (which once made inspect print 10 GB of indentation)
  const auto chain = [](int depth) {
    std::string t =
        "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n";
    for (int i = 1; i < depth; ++i)
      t += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n";
    return t;
  };
  CHECK_THROWS_WITH(parse_bvh(chain(257), "d.bvh"),
                    Catch::StartsWith("[bvh] d.bvh:") && Catch::Contains("nested deeper than 256 levels"));
  CHECK_THROWS_WITH(parse_bvh(chain(100000), "d.bvh"), Catch::Contains("nested deeper than 256 levels"));
  std::string deep =
      "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n";
  const int depth = 256;
  for (int i = 1; i < depth; ++i)
    deep += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n";
  for (int i = 0; i < depth; ++i) deep += "}\n";
  deep += "MOTION\nFrames: 1\nFrame Time: 0.0333333\n0 0 0 0 0 0";
  for (int i = 1; i < depth; ++i) deep += " 0 0 0";
  deep += "\n";
  const BvhData d = parse_bvh(deep, "deep.bvh");
  CHECK(d.skeleton.joints.size() == static_cast<size_t>(depth));
  CHECK(parse_bvh(format_bvh(d), "deep2.bvh").skeleton.joints.size() == static_cast<size_t>(depth));
  const Clip dc = clip_from_bvh(d);
  CHECK(dc.skeleton.num_joints() == 1);  // one frame: every leaf is constant, dropped up to the root
  // a sign after a sign is not a number ('+3' is, above)
  CHECK_THROWS_WITH(parse_bvh(head + "Frames: 1\nFrame Time: 0.0333333\n0 +-90 0 0 0 0\n", "a.bvh"),
                    Catch::Contains("a.bvh:14") && Catch::Contains("expected a number, got '+-90'"));
}
