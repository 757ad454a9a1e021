// Id maps (model/infer/idmap.h): the grammar's frame counts, seconds and names, ramp and smooth weights at frames
// computed by hand from SPEC §6, switch points, both encodings, the JSON forms (segments, weights, files),
// every error with the offending token in its message, clip-name rules, and a fuzz test: random and
// mutated maps and JSON texts give a valid map or an sb::Error, never a crash, a hang or a NaN.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "base/check.h"
#include "model/infer/idmap.h"

using namespace sb::model;
using Catch::Contains;
using Catch::WithinAbs;

namespace {

MapContext ctx2() {
  MapContext c;
  c.motions = 2;
  c.names = {"walk", "run"};
  return c;
}

MapContext ctx3() {
  MapContext c;
  c.motions = 3;
  c.names = {"walk", "run", "jump"};
  return c;
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const sb::Error& e) {
    return e.message();
  }
  return "no error";
}

std::string map_error(const std::string& text, const MapContext& c = ctx2()) {
  return error_of([&] { parse_map(text, c); });
}

std::string json_error(const std::string& text, const MapContext& c = ctx2()) {
  return error_of([&] { parse_map_json(text, c); });
}

// Every invariant a map must satisfy, whatever produced it.
void check_valid(const IdMap& m, const MapContext& c) {
  REQUIRE(m.frames >= 1);
  REQUIRE(m.frames <= c.max_frames);
  REQUIRE(m.motions == c.motions);
  REQUIRE(m.weights.size() == static_cast<size_t>(m.frames * m.motions));
  for (int64_t t = 0; t < m.frames; ++t) {
    double s = 0;
    for (int64_t k = 0; k < m.motions; ++k) {
      const double w = m.weight(t, k);
      REQUIRE(std::isfinite(w));
      REQUIRE(w >= 0);
      s += w;
    }
    REQUIRE(std::abs(s - 1.0) < 1e-9);
  }
  for (const auto& sw : m.switches) {
    REQUIRE(std::isfinite(sw.at));
    REQUIRE(sw.at >= 0);
    REQUIRE(sw.at <= static_cast<double>(m.frames));
    REQUIRE(sw.from != sw.to);
  }
  for (IdEncoding e : {IdEncoding::scalar, IdEncoding::onehot}) {
    const EncodedMap enc = encode_map(m, e, 3, 18);
    REQUIRE(enc.data.size() == static_cast<size_t>(enc.channels * enc.frames));
    for (float v : enc.data) REQUIRE(std::isfinite(v));
  }
}

}  // namespace

TEST_CASE("idmap: 0:60,ramp:15,1:60 is 135 frames with the SPEC 6 ramp", "[model]") {
  const IdMap m = parse_map("0:60,ramp:15,1:60", ctx2());
  check_valid(m, ctx2());
  REQUIRE(m.frames == 135);
  CHECK(m.weight(0, 0) == 1.0);
  CHECK(m.weight(59, 0) == 1.0);
  CHECK(m.weight(59, 1) == 0.0);
  // u = (t - 60 + 0.5) / 15: frame 60 -> 1/30, frame 67 -> 1/2, frame 74 -> 29/30.
  CHECK_THAT(m.weight(60, 1), WithinAbs(1.0 / 30, 1e-15));
  CHECK_THAT(m.weight(60, 0), WithinAbs(29.0 / 30, 1e-15));
  CHECK_THAT(m.weight(67, 1), WithinAbs(0.5, 1e-15));
  CHECK_THAT(m.weight(74, 1), WithinAbs(29.0 / 30, 1e-15));
  CHECK(m.weight(75, 1) == 1.0);
  CHECK(m.weight(134, 1) == 1.0);
  REQUIRE(m.switches.size() == 1);
  CHECK(m.switches[0].at == 67.5);  // b = s + r/2
  CHECK(m.switches[0].from == 0);
  CHECK(m.switches[0].to == 1);
  CHECK(m.switches[0].start == 60);
  CHECK(m.switches[0].frames == 15);
  CHECK(m.switches[0].kind == Transition::ramp);
  REQUIRE(m.segments.size() == 2);
  CHECK(m.segments[1].start == 75);
  CHECK(m.segments[1].transition_frames == 15);
  CHECK(m.to_string() == "0:60,ramp:15,1:60");
  CHECK(m.dominant(0) == 0);
  CHECK(m.dominant(67) == 0);  // tie: lowest index
  CHECK(m.dominant(68) == 1);
}

TEST_CASE("idmap: smoothstep transitions", "[model]") {
  const IdMap m = parse_map("1:60,smooth:10,0:30", ctx2());
  check_valid(m, ctx2());
  REQUIRE(m.frames == 100);
  // Incoming motion 0 gets f(u) = 3u^2 - 2u^3, u = (t - 60 + 0.5) / 10.
  CHECK_THAT(m.weight(60, 0), WithinAbs(0.00725, 1e-15));  // u = 0.05
  CHECK_THAT(m.weight(62, 0), WithinAbs(0.15625, 1e-15));  // u = 0.25
  CHECK_THAT(m.weight(67, 0), WithinAbs(0.84375, 1e-15));  // u = 0.75
  CHECK_THAT(m.weight(67, 1), WithinAbs(0.15625, 1e-15));
  REQUIRE(m.switch_points() == std::vector<double>{65.0});
  CHECK(m.switches[0].kind == Transition::smooth);
  CHECK(m.switches[0].from == 1);
  CHECK(m.switches[0].to == 0);
  CHECK(transition_curve(Transition::smooth, 0.0) == 0.0);
  CHECK(transition_curve(Transition::smooth, 1.0) == 1.0);
  CHECK(transition_curve(Transition::ramp, 0.3) == 0.3);
}

TEST_CASE("idmap: switch points of hard switches, transitions and no-op transitions", "[model]") {
  const IdMap m = parse_map("0:30,1:30,ramp:10,0:30,smooth:5,1:10", ctx2());
  check_valid(m, ctx2());
  CHECK(m.frames == 115);
  CHECK(m.switch_points() == std::vector<double>{30.0, 65.0, 102.5});
  CHECK(m.switches[0].kind == Transition::hard);
  CHECK(m.switches[0].frames == 0);
  CHECK(m.weight(29, 0) == 1.0);
  CHECK(m.weight(30, 1) == 1.0);
  // A transition between a motion and itself is allowed and changes nothing (it still takes its frames).
  const IdMap same = parse_map("0:30,ramp:10,0:30", ctx2());
  CHECK(same.frames == 70);
  CHECK(same.switches.empty());
  for (int64_t t = 0; t < same.frames; ++t) CHECK(same.weight(t, 0) == 1.0);
  CHECK(parse_map("0:30,0:30", ctx2()).switches.empty());
  CHECK(parse_map("1:10,ramp:1,0:10", ctx2()).switch_points() == std::vector<double>{10.5});
}

TEST_CASE("idmap: durations in seconds round to the nearest frame", "[model]") {
  CHECK(parse_map("0:2s,1:1.5s", ctx2()).frames == 105);
  CHECK(parse_map("0:2s,1:1.5s", ctx2()).switch_points() == std::vector<double>{60.0});
  CHECK(parse_map("0:4s", ctx2()).frames == 120);
  CHECK(parse_map("0:.5s", ctx2()).frames == 15);
  CHECK(parse_map("0:0.05s", ctx2()).frames == 2);   // 1.5 frames: halves round up
  CHECK(parse_map("0:1.45s", ctx2()).frames == 44);  // 43.5
  CHECK(parse_map("0:0.04s", ctx2()).frames == 1);   // 1.2
  CHECK(parse_map("0:60f", ctx2()).frames == 60);
  CHECK(parse_map("0:1s,ramp:0.5s,1:1s", ctx2()).frames == 75);
  MapContext c = ctx2();
  c.fps = 24;
  CHECK(parse_map("0:1.5s", c).frames == 36);
}

TEST_CASE("idmap: motions by clip name", "[model]") {
  const IdMap m = parse_map(" walk : 30 , smooth:0.5s, run:1s ", ctx2());
  check_valid(m, ctx2());
  CHECK(m.frames == 75);
  CHECK(m.segments[0].motion == 0);
  CHECK(m.segments[1].motion == 1);
  CHECK(m.switch_points() == std::vector<double>{37.5});
  CHECK(m.to_string() == "0:30,smooth:15,1:30");
  CHECK(parse_map("Walk:10", ctx2()).segments[0].motion == 0);  // case-insensitive when unique
  MapContext cmu;
  cmu.motions = 2;
  cmu.names = {"01_01", "01_03"};
  CHECK(parse_map("01_03:10,ramp:5,01_01:10", cmu).segments[0].motion == 1);
  CHECK(parse_map("01:10", cmu).segments[0].motion == 1);  // digits only: an index
  // A name with a colon: the duration follows the last ':'.
  MapContext colon;
  colon.motions = 2;
  colon.names = {"take:1", "take:2"};
  CHECK(parse_map("take:2:10", colon).segments[0].motion == 1);
}

TEST_CASE("idmap: scalar and one-hot encodings", "[model]") {
  SECTION("auto is scalar for K = 2: every channel holds v = sum k w_k") {
    const IdMap m = parse_map("0:60,ramp:15,1:60", ctx2());
    CHECK(resolve_id_encoding(IdEncoding::automatic, 2) == IdEncoding::scalar);
    const EncodedMap e = encode_map(m, IdEncoding::automatic, 29, 174);
    CHECK(e.encoding == IdEncoding::scalar);
    REQUIRE(e.channels == 174);
    REQUIRE(e.frames == 135);
    CHECK(e.at(0, 0) == 0.0f);
    CHECK(e.at(0, 60) == static_cast<float>(1.0 / 30));
    CHECK(e.at(173, 67) == 0.5f);
    CHECK(e.at(100, 134) == 1.0f);
    for (int64_t c = 0; c < e.channels; ++c)
      for (int64_t t = 0; t < e.frames; ++t) REQUIRE(e.at(c, t) == e.at(0, t));
  }
  SECTION("training maps: v = k, w = e_k") {
    const EncodedMap s = encode_map(constant_map(1, 20, 2), IdEncoding::scalar, 4, 24);
    for (float v : s.data) REQUIRE(v == 1.0f);
    const EncodedMap o = encode_map(constant_map(2, 20, 3), IdEncoding::automatic, 4, 24);
    CHECK(o.encoding == IdEncoding::onehot);
    REQUIRE(o.channels == 24);
    for (int64_t c = 0; c < 24; ++c) CHECK(o.at(c, 7) == (c % 6 == 2 ? 1.0f : 0.0f));
  }
  SECTION("one-hot blending 0 -> 2 never gives weight to 1") {
    const IdMap m = parse_map("walk:20,ramp:20,jump:20", ctx3());
    check_valid(m, ctx3());
    const EncodedMap e = encode_map(m, IdEncoding::automatic, 29, 174);
    CHECK(e.encoding == IdEncoding::onehot);
    REQUIRE(e.channels == 6 * 29);
    for (int64_t ent = 0; ent < 29; ++ent)
      for (int64_t t = 0; t < e.frames; ++t) {
        REQUIRE(e.at(ent * 6 + 1, t) == 0.0f);
        REQUIRE(e.at(ent * 6 + 0, t) == static_cast<float>(m.weight(t, 0)));
        REQUIRE(e.at(ent * 6 + 2, t) == static_cast<float>(m.weight(t, 2)));
        for (int64_t c = 3; c < 6; ++c) REQUIRE(e.at(ent * 6 + c, t) == 0.0f);
      }
    CHECK_THAT(e.at(6 + 2, 20), WithinAbs(0.025, 1e-7));
    // The scalar code of the same map passes through v = 1, i.e. through motion 1.
    const EncodedMap s = encode_map(m, IdEncoding::scalar, 29, 174);
    CHECK_THAT(s.at(0, 29), WithinAbs(0.95, 1e-6));
    CHECK_THAT(s.at(0, 30), WithinAbs(1.05, 1e-6));
  }
  SECTION("block width q = max(6, K)") {
    CHECK(onehot_block(2) == 6);
    CHECK(onehot_block(8) == 8);
    CHECK(map_channels(IdEncoding::onehot, 8, 29, 174) == 232);
    CHECK(map_channels(IdEncoding::onehot, 2, 29, 174) == 174);
    CHECK(map_channels(IdEncoding::automatic, 2, 29, 174) == 174);
    MapContext c8;
    c8.motions = 8;
    const EncodedMap e = encode_map(parse_map("7:5,smooth:4,3:5", c8), IdEncoding::onehot, 2, 12);
    REQUIRE(e.channels == 16);
    CHECK(e.at(8 + 7, 0) == 1.0f);
    CHECK(e.at(8 + 3, 13) == 1.0f);
  }
  SECTION("option names") {
    CHECK(parse_id_encoding("auto") == IdEncoding::automatic);
    CHECK(parse_id_encoding("onehot") == IdEncoding::onehot);
    CHECK(std::string(id_encoding_name(IdEncoding::scalar)) == "scalar");
    CHECK_THAT(error_of([] { parse_id_encoding("one-hot"); }), Contains("auto, scalar or onehot"));
  }
}

TEST_CASE("idmap: JSON segments form", "[model]") {
  const IdMap a = parse_map("0:60,ramp:15,1:60", ctx2());
  const IdMap b = parse_map_json(
      R"({"segments": [{"motion": 0, "frames": 60}, {"ramp": 15}, {"motion": "run", "seconds": 2.0}]})", ctx2());
  check_valid(b, ctx2());
  CHECK(b.frames == 135);
  CHECK(b.weights == a.weights);
  CHECK(b.switch_points() == a.switch_points());
  const IdMap c = parse_map_json(R"({"segments": [{"motion": "walk", "seconds": 0.05}, {"smooth": "0.5s"},
                                    {"motion": 1, "frames": 3.0}]})",
                                 ctx2());
  CHECK(c.frames == 2 + 15 + 3);
  CHECK(c.segments[1].enter == Transition::smooth);
  // to_json reads back to the same map.
  const IdMap back = parse_map_json(sb::io::json::dump(a.to_json(), 2), ctx2());
  CHECK(back.weights == a.weights);
  CHECK(back.to_string() == a.to_string());
}

TEST_CASE("idmap: JSON weights form", "[model]") {
  const IdMap m = parse_map_json(R"({"weights": [[1, 0], [3, 1], [0, 2], [0, 0.5]]})", ctx2());
  check_valid(m, ctx2());
  REQUIRE(m.frames == 4);
  CHECK(m.weight(1, 0) == 0.75);
  CHECK(m.weight(1, 1) == 0.25);
  CHECK(m.weight(2, 1) == 1.0);
  CHECK(m.from_weights());
  // Dominant motion changes between frames 1 and 2; the weights cross at 1 + 0.5/1.5 (frame centres).
  REQUIRE(m.switches.size() == 1);
  CHECK_THAT(m.switches[0].at, WithinAbs(1.0 + 1.0 / 3.0 + 0.5, 1e-12));
  CHECK(m.switches[0].kind == Transition::soft);
  CHECK_THROWS_AS(m.to_string(), sb::Error);
  // The weights of a segment map, given explicitly, give the same switch points (ramp, smooth, odd and
  // even lengths, hard switches).
  for (const char* text : {"0:60,ramp:15,1:60", "1:20,smooth:16,0:20,1:5", "0:10,1:10,ramp:4,0:3"}) {
    const IdMap seg = parse_map(text, ctx2());
    const IdMap w = parse_map_json(sb::io::json::dump(map_from_weights(seg.weights, seg.frames, 2).to_json()), ctx2());
    REQUIRE(w.switches.size() == seg.switches.size());
    for (size_t i = 0; i < w.switches.size(); ++i) {
      CHECK_THAT(w.switches[i].at, WithinAbs(seg.switches[i].at, 1e-9));
      CHECK(w.switches[i].from == seg.switches[i].from);
      CHECK(w.switches[i].to == seg.switches[i].to);
    }
    for (size_t i = 0; i < w.weights.size(); ++i) CHECK_THAT(w.weights[i], WithinAbs(seg.weights[i], 1e-15));
  }
  // Huge values normalise without overflow.
  const IdMap big = parse_map_json(R"({"weights": [[1e308, 1e308]]})", ctx2());
  CHECK(big.weight(0, 0) == 0.5);
}

TEST_CASE("idmap: map arguments from files and inline JSON", "[model]") {
  const auto dir = std::filesystem::temp_directory_path() / "skelblend_idmap_test";
  std::filesystem::create_directories(dir);
  const auto path = (dir / "blend.json").string();
  {
    std::ofstream out(path);
    out << "{\"segments\": [\n  {\"motion\": \"walk\", \"frames\": 10},\n  {\"ramp\": 4},\n  {\"motion\": 1, "
           "\"frames\": 0}\n]}\n";
  }
  CHECK_THAT(error_of([&] { read_map_argument(path, ctx2()); }),
             Contains("segments[2] (line 4, column 3)") && Contains("zero length"));
  {
    std::ofstream out(path);
    out << "{\"segments\": [{\"motion\": \"walk\", \"frames\": 10}, {\"ramp\": 4}, {\"motion\": 1, \"frames\": 6}]}";
  }
  CHECK(read_map_argument(path, ctx2()).frames == 20);
  {
    std::ofstream out(path);
    out << "{\"weights\": [[1, 0],\n [0, 1],]}";
  }
  CHECK_THAT(error_of([&] { read_map_argument(path, ctx2()); }),
             Contains("[idmap] " + path + ": line 2, column 9: trailing comma"));
  CHECK_THAT(error_of([&] { read_map_argument((dir / "missing.json").string(), ctx2()); }),
             Contains("cannot read the map file"));
  std::filesystem::remove_all(dir);
  CHECK(read_map_argument(R"( {"weights": [[0, 1]]} )", ctx2()).frames == 1);
  CHECK(read_map_argument("0:5,1:5", ctx2()).frames == 10);
}

TEST_CASE("idmap: grammar errors name the offending token", "[model]") {
  CHECK_THAT(map_error("0:60,2:30"),
             Contains("[idmap] token 2 '2:30' (column 6): motion 2 is not trained") && Contains("0 'walk', 1 'run'"));
  CHECK_THAT(map_error("walk:30,jog:10"),
             Contains("token 2 'jog:10'") && Contains("unknown motion 'jog'") && Contains("0 'walk', 1 'run'"));
  CHECK_THAT(map_error("0:60,ramp:-5,1:60"), Contains("[idmap] token 2 'ramp:-5' (column 6): negative length -5"));
  CHECK_THAT(map_error("0:-5"), Contains("token 1 '0:-5'") && Contains("negative length"));
  CHECK_THAT(map_error("0:60,1:0"), Contains("token 2 '1:0'") && Contains("zero length"));
  CHECK_THAT(map_error("0:60,ramp:0,1:60"), Contains("token 2 'ramp:0'") && Contains("zero length"));
  CHECK_THAT(map_error("0:0s"), Contains("zero length"));
  CHECK_THAT(map_error("0:0.01s"), Contains("token 1 '0:0.01s'") && Contains("rounds to 0 frames"));
  CHECK_THAT(map_error("0:abc"), Contains("token 1 '0:abc'") && Contains("malformed length 'abc'"));
  CHECK_THAT(map_error("0:1.5"), Contains("malformed length '1.5'"));
  CHECK_THAT(map_error("0:5.s"), Contains("malformed length"));
  CHECK_THAT(map_error("0:"), Contains("token 1 '0:'") && Contains("missing length"));
  CHECK_THAT(map_error(":10"), Contains("missing motion"));
  CHECK_THAT(map_error("0:60,1"), Contains("token 2 '1'") && Contains("expected motion:length"));
  CHECK_THAT(map_error("0:60,ramp,1:60"), Contains("token 2 'ramp'") && Contains("ramp needs a length"));
  CHECK_THAT(map_error("-1:60"), Contains("token 1 '-1:60'") && Contains("non-negative integer"));
  CHECK_THAT(map_error("ramp:10,0:60"), Contains("token 1 'ramp:10'") && Contains("cannot start the map"));
  CHECK_THAT(map_error("0:60,smooth:10"), Contains("token 2 'smooth:10'") && Contains("cannot end the map"));
  CHECK_THAT(map_error("0:60,ramp:10,smooth:5,1:60"),
             Contains("token 3 'smooth:5'") && Contains("two transitions in a row"));
  CHECK_THAT(map_error(""), Contains("[idmap] empty map"));
  CHECK_THAT(map_error("   "), Contains("[idmap] empty map"));
  CHECK_THAT(map_error("0:60,,1:60"), Contains("token 2 '' (column 6): empty token"));
  CHECK_THAT(map_error("0:60,"), Contains("token 2") && Contains("empty token"));
  CHECK_THAT(map_error("0:60 1:60"), Contains("unknown motion '0:60 1'") && Contains("separated by ','"));
  CHECK_THAT(map_error("0:2000000"), Contains("exceeds the 100000-frame limit"));
  CHECK_THAT(map_error("0:60000,1:60000"), Contains("token 2") && Contains("grows past"));
  CHECK_THAT(map_error("0:99999999999999999999"), Contains("exceeds"));
  MapContext none;
  CHECK_THAT(map_error("0:10", none), Contains("no motions"));
}

TEST_CASE("idmap: JSON errors name the offending field", "[model]") {
  CHECK_THAT(json_error("[1, 2"), Contains("[idmap] JSON map: line 1, column 6"));
  CHECK_THAT(json_error("[]"), Contains("must be an object"));
  CHECK_THAT(json_error(R"({"segment": []})"), Contains("unknown key \"segment\""));
  CHECK_THAT(json_error(R"({})"), Contains("needs \"segments\" or \"weights\""));
  CHECK_THAT(json_error(R"({"segments": [], "weights": []})"), Contains("not both"));
  CHECK_THAT(json_error(R"({"segments": []})"), Contains("empty map"));
  CHECK_THAT(json_error(R"({"weights": []})"), Contains("empty map"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 5, "frames": 3}]})"),
             Contains("segments[0] (line 1, column 15)") && Contains("motion 5 is not trained"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": "jog", "frames": 3}]})"),
             Contains("unknown motion 'jog'") && Contains("'walk'"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 1.5, "frames": 3}]})"), Contains("index or a clip name"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 0, "frames": 3, "seconds": 1}]})"), Contains("one of them"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 0}]})"), Contains("one of them"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 0, "frames": -3}]})"), Contains("negative length -3"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 0, "frames": 2.5}]})"), Contains("whole number"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 0, "frames": "3"}]})"), Contains("must be a number"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 0, "seconds": 0.001}]})"), Contains("rounds to 0 frames"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 0, "seconds": 1e300}]})"), Contains("exceeds"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 0, "frames": 3, "speed": 2}]})"),
             Contains("unknown key \"speed\""));
  CHECK_THAT(json_error(R"({"segments": [{"ramp": 3}, {"motion": 0, "frames": 3}]})"),
             Contains("segments[0]") && Contains("cannot start"));
  CHECK_THAT(
      json_error(
          R"({"segments": [{"motion": 0, "frames": 3}, {"ramp": 3}, {"smooth": 2}, {"motion": 1, "frames": 3}]})"),
      Contains("segments[2]") && Contains("two transitions in a row"));
  CHECK_THAT(json_error(R"({"segments": [{"motion": 0, "frames": 3}, {"ramp": -2}, {"motion": 1, "frames": 3}]})"),
             Contains("segments[1]") && Contains("negative length"));
  CHECK_THAT(
      json_error(R"({"segments": [{"motion": 0, "frames": 3}, {"ramp": 2, "smooth": 2}, {"motion": 1, "frames": 3}]})"),
      Contains("exactly one of"));
  CHECK_THAT(
      json_error(R"({"segments": [{"motion": 0, "frames": 3}, {"ramp": 2, "x": 1}, {"motion": 1, "frames": 3}]})"),
      Contains("only its \"ramp\" key"));
  CHECK_THAT(json_error(R"({"segments": [7]})"), Contains("expected an object"));
  CHECK_THAT(json_error("{\"weights\": [[1, 0],\n  [0.5, -0.5]]}"),
             Contains("[idmap] weights[1] (line 2, column 3): negative weight -0.5 for motion 1"));
  CHECK_THAT(json_error(R"({"weights": [[1, 0], [0, 0]]})"),
             Contains("weights[1]") && Contains("all weights are zero"));
  CHECK_THAT(json_error(R"({"weights": [[1, 0, 0]]})"), Contains("weights[0]") && Contains("3 weights for K = 2"));
  CHECK_THAT(json_error(R"({"weights": [[1, null]]})"), Contains("not a number"));
  CHECK_THAT(json_error(R"({"weights": [1, 0]})"), Contains("weights[0]") && Contains("expected an array"));
  CHECK_THAT(json_error(R"({"weights": {}})"), Contains("array of rows"));
  CHECK_THAT(error_of([] { map_from_weights({0.5, NAN}, 1, 2); }), Contains("frame 0") && Contains("not finite"));
  CHECK_THAT(error_of([] { constant_map(2, 10, 2); }), Contains("not trained"));
}

TEST_CASE("idmap: clip names must stay addressable", "[model]") {
  CHECK(clip_name_problem("walk").empty());
  CHECK(clip_name_problem("01_01").empty());
  CHECK_THAT(clip_name_problem("ramp"), Contains("reserved"));
  CHECK_THAT(clip_name_problem("Smooth"), Contains("reserved"));
  CHECK_THAT(clip_name_problem("12"), Contains("digits"));
  CHECK_THAT(clip_name_problem("a,b"), Contains("','"));
  CHECK_THAT(clip_name_problem(" a"), Contains("white space"));
  CHECK_THAT(clip_name_problem(""), Contains("empty"));
  CHECK_NOTHROW(check_clip_names({"walk", "run"}));
  CHECK_THAT(error_of([] { check_clip_names({"walk", "ramp"}); }), Contains("clip 1") && Contains("reserved"));
  CHECK_THAT(error_of([] { check_clip_names({"walk", "walk"}); }), Contains("both named 'walk'"));
  // Names that are reserved can never be reached: ramp/smooth tokens are always transitions.
  MapContext c;
  c.motions = 2;
  c.names = {"ramp", "b"};
  CHECK_THAT(map_error("ramp:10", c), Contains("cannot start"));
  MapContext dup;
  dup.motions = 2;
  dup.names = {"a", "a"};
  CHECK_THAT(map_error("a:10", dup), Contains("ambiguous"));
}

TEST_CASE("idmap: fuzz, random and mutated maps never crash or give NaN", "[model]") {
  MapContext c = ctx3();
  c.max_frames = 5000;  // keeps every accepted map small, so the test stays fast
  // Random maps are built from plausible and broken parts, so that both outcomes are common.
  const std::vector<std::string> motions = {"0", "1", "2", "walk", "run", "jump", "Jump", "3", "-1", "x", "", "01"};
  const std::vector<std::string> lengths = {"1",     "15",  "60", "0",    "-5",  "1.5s", "0.5s", ".5s",     "2s",
                                            "0.01s", "abc", "7f", "4999", "1e3", "",     "5.",   "\xC3\xA9"};
  const std::vector<std::string> seps = {",", ",", ",", ", ", ",,", " "};
  const std::vector<std::string> valid = {"0:60,ramp:15,1:60", "walk:1s,smooth:0.5s,jump:2s,2:10,ramp:3,run:.5s",
                                          "2:5,ramp:1,2:5"};
  const std::vector<std::string> json_seeds = {
      R"({"segments": [{"motion": 0, "frames": 60}, {"ramp": 15}, {"motion": "jump", "seconds": 1.5}]})",
      R"({"weights": [[1, 0, 0], [0.5, 0, 0.5], [0, 0, 2]]})",
      R"({"segments": [{"motion": "run", "frames": 6}, {"smooth": "0.2s"}, {"motion": 2, "frames": 3}]})"};
  std::mt19937 rng(4242);
  int ok[3] = {0, 0, 0}, errors = 0;
  auto attempt = [&](int kind, auto&& parse) {
    try {
      const IdMap m = parse();
      check_valid(m, c);
      ++ok[kind];
    } catch (const sb::Error& e) {
      REQUIRE_THAT(e.message(), Catch::StartsWith("[idmap] "));
      ++errors;
    }
  };
  auto mutate = [&](std::string s, const std::string& alphabet) {
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int e = 0; e < edits; ++e) {
      const size_t pos = s.empty() ? 0 : rng() % s.size();
      const char ch = alphabet[rng() % alphabet.size()];
      switch (rng() % 4) {
        case 0:
          if (!s.empty()) s[pos] = ch;
          break;
        case 1:
          s.insert(s.begin() + static_cast<long>(pos), ch);
          break;
        case 2:
          if (!s.empty()) s.erase(pos, 1 + rng() % 3);
          break;
        default:
          s = s.substr(0, pos);
          break;
      }
    }
    return s;
  };
  for (int i = 0; i < 300; ++i) {  // random maps
    std::string s;
    const int n = 1 + static_cast<int>(rng() % 6);
    for (int j = 0; j < n; ++j) {
      if (j) s += seps[rng() % seps.size()];
      const unsigned r = rng() % 8;
      s += r < 2 ? (r == 0 ? "ramp" : "smooth") : motions[rng() % motions.size()];
      s += ":" + lengths[rng() % lengths.size()];
    }
    attempt(0, [&] { return parse_map(s, c); });
  }
  for (int i = 0; i < 300; ++i) {  // mutated valid maps
    const std::string s = mutate(valid[i % valid.size()], "0123456789:,.sramp-smooth walkjumprun");
    attempt(1, [&] { return parse_map(s, c); });
  }
  for (int i = 0; i < 300; ++i) {  // mutated JSON maps
    const std::string s = mutate(json_seeds[i % json_seeds.size()], "{}[]\",:0123456789.e-motionframesrampweights ");
    attempt(2, [&] { return read_map_argument(s, c); });
  }
  INFO("valid maps: " << ok[0] << " random, " << ok[1] << " mutated, " << ok[2] << " JSON; " << errors << " errors");
  CHECK(ok[0] > 0);
  CHECK(ok[1] > 0);
  CHECK(ok[2] > 0);
  CHECK(errors > 300);
}
