// A model file is untrusted input (issue 8, docs/checkpoint-format.md "Trust"): each case here is a
// well-formed file (valid container, CRC-64 re-sealed) whose entry lies, and each must be refused with an
// sb::Error that names the file and the entry, before anything indexes with the lie. Before these checks
// most of them crashed (train.group -1 on resume, source_index 1e9 or parents 1e9 in blend) or were
// accepted silently (source_index 5000, parents 99 / cycles / self, first_channel 100000, frame time 0).
#include <catch2/catch.hpp>
#include <limits>

#include "io/export.h"
#include "support/model_edit.h"

using namespace sb;
using namespace sb::test;
using Catch::Matchers::Contains;
using io::json::Value;

namespace {

io::Checkpoint good() { return io::Checkpoint::load(tiny_model_file().path); }
// The same model in format 1, which also stored the network configuration (tests/model/test_model_format.cpp).
io::Checkpoint good_v1() { return io::Checkpoint::load(tiny_model_file().path_v1); }

// Writes the edited model next to the good one and returns its path.
std::string edited(const io::Checkpoint& ck, const std::string& name) {
  const std::string p = tiny_model_file().dir + "/" + name + ".skb";
  write_model(p, ck);
  return p;
}

// load_model refuses the file, naming it and the entry, and the message contains `detail`.
void refused(const io::Checkpoint& ck, const std::string& entry, const std::string& detail) {
  const std::string p = edited(ck, "bad");
  INFO("entry " << entry << ", expecting: " << detail);
  CHECK_THROWS_WITH(model::load_model(p), Contains("[model] " + p + ": entry '" + entry + "': ") && Contains(detail));
}

Value arr(std::initializer_list<Value> v) { return Value::array(v); }

}  // namespace

TEST_CASE("model trust: the tiny model loads, and generate / blend / reconstruct write readable BVH",
          "[model][trust]") {
  model::Model m = model::load_model(tiny_model_file().path);
  REQUIRE(m.K() == 2);
  CHECK(m.motions[0].skeleton.num_joints() == 9);
  CHECK(m.motions[0].rig.bvh.joints.size() == 11);
  CHECK(m.motions[0].rig.collapsed == std::vector<int>{0});
  use_model(m, tiny_model_file().dir + "/out.bvh");
}

TEST_CASE("model trust: the example message of issue 8", "[model][trust]") {
  const std::string p =
      edited(with_json(good(), "motion1.skeleton", {"source_index", "3"}, Value(int64_t(1000000000))), "m");
  CHECK_THROWS_WITH(model::load_model(p),
                    "[model] " + p + ": entry 'motion1.skeleton': source_index[3] = 1000000000 is outside 0..10");
}

TEST_CASE("model trust: train.group, iteration and finished are checked before resume uses them", "[model][trust]") {
  const auto& f = tiny_model_file();
  const model::Options o = model::model_options(f.path);
  model::Trainer tr(tiny_motions(f, o), o);
  struct Case {
    int64_t group, iteration, finished;
    const char* entry;
  };
  // 2 groups of 1 iteration: not finished means group 0..1 and iteration 0..1; finished means group 2.
  for (const Case& c : {Case{-1, 0, 0, "train.group"}, Case{2, 0, 0, "train.group"}, Case{1 << 30, 0, 0, "train.group"},
                        Case{-5, 0, 1, "train.group"}, Case{0, -1, 0, "train.iteration"},
                        Case{0, int64_t(1) << 40, 0, "train.iteration"}, Case{2, 1, 1, "train.iteration"},
                        Case{0, 0, 2, "train.finished"}, Case{0, 0, -1, "train.finished"}}) {
    io::Checkpoint ck = with_i64(with_i64(with_i64(good(), "train.group", c.group), "train.iteration", c.iteration),
                                 "train.finished", c.finished);
    const std::string p = edited(ck, "progress");
    INFO("group " << c.group << " iteration " << c.iteration << " finished " << c.finished);
    CHECK_THROWS_WITH(model::restore_trainer(tr, p), Contains("[model] " + p + ": entry '" + c.entry + "'"));
    CHECK_THROWS_WITH(model::load_model(p), Contains("[model] " + p + ": entry '" + c.entry + "'"));
  }
  // Through the CLI, as the issue reproduced it (a segmentation fault before): exit 1, the entry named.
  const std::string p = edited(with_i64(good(), "train.group", -1), "resume");
  const CliRun r = run_cli("train " + f.clips[0] + " " + f.clips[1] + " -o " + p + " --resume --quiet");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Contains("[model] " + p + ": entry 'train.group': -1 is outside 0..1"));
  // The boundary itself is fine (the group is the stored one: its Adam state must match).
  model::restore_trainer(tr, edited(with_i64(good(), "train.iteration", 1), "ok"));
  CHECK(tr.state().iteration == 1);
}

TEST_CASE("model trust: resume checks the Adam state and the fake pools", "[model][trust]") {
  const auto& f = tiny_model_file();
  const model::Options o = model::model_options(f.path);
  model::Trainer tr(tiny_motions(f, o), o);
  io::Checkpoint ck = good();
  REQUIRE(ck.has("train.adam_g.v0"));
  Tensor v = ck.tensor("train.adam_g.v0");
  std::vector<double> x = v.to_vector();
  x[0] = -1;
  std::string p = edited(with_tensor(ck, "train.adam_g.v0", from_vector(x, v.shape(), v.dtype())), "adam");
  CHECK_THROWS_WITH(model::restore_trainer(tr, p), Contains("entry 'train.adam_g.v0': holds a negative second moment"));
  p = edited(with_tensor(ck, "train.adam_g.m0", from_vector({1, 2}, {2})), "adam");
  CHECK_THROWS_WITH(model::restore_trainer(tr, p), Contains("entry 'train.adam_g.m0': is"));
  p = edited(with_tensor(ck, "train.adam_d.step", from_indices({-3})), "adam");
  CHECK_THROWS_WITH(model::restore_trainer(tr, p), Contains("entry 'train.adam_d.step': a negative step count"));
  p = edited(with_tensor(ck, "train.rng_offset", from_indices({1, 2})), "rng");
  CHECK_THROWS_WITH(model::restore_trainer(tr, p), Contains("entry 'train.rng_offset'"));
}

TEST_CASE("model trust: source_index out of range or repeated", "[model][trust]") {
  for (int64_t v : {int64_t(1000000000), int64_t(-100000000), int64_t(5000), int64_t(11), int64_t(-1),
                    std::numeric_limits<int64_t>::max()})
    refused(with_json(good(), "motion0.skeleton", {"source_index", "3"}, Value(v)), "motion0.skeleton",
            fmt::format("source_index[3] = {} is outside 0..10", v));
  refused(with_json(good(), "motion0.skeleton", {"source_index", "3"}, Value(1.5)), "motion0.skeleton",
          "source_index[3] must be an integer, got 1.5");
  refused(with_json(good(), "motion0.skeleton", {"source_index", "4"}, Value(5)), "motion0.skeleton",
          "source_index[4] = 5 is also source_index[3]");
  // In range, but not the joint of that name.
  refused(with_json(good(), "motion0.skeleton", {"source_index", "3"}, Value(4)), "motion0.skeleton",
          "names[3] 'LeftUpLeg' is not the name of its source joint 4 ('HeadTip')");
  refused(with_json(good(), "motion0.skeleton", {"source_index", "0"}, Value(0)), "motion0.skeleton",
          "is not the name of its source joint 0");
}

TEST_CASE("model trust: kept parents must form the source rig's tree", "[model][trust]") {
  for (int64_t v : {int64_t(1000000000), int64_t(99), int64_t(3), int64_t(4), int64_t(-1), int64_t(-7)})
    refused(with_json(good(), "motion1.skeleton", {"parents", "3"}, Value(v)), "motion1.skeleton",
            fmt::format("parents[3] = {} is outside 0..2", v));  // 3: itself; 4: a cycle through joint 4
  refused(with_json(good(), "motion0.skeleton", {"parents", "0"}, Value(0)), "motion0.skeleton",
          "parents[0] = 0: joint 0 must be the root (parent -1)");
  // A tree, but not the rig's: LeftLeg's nearest kept ancestor is LeftUpLeg (3), not Spine (1).
  refused(with_json(good(), "motion0.skeleton", {"parents", "4"}, Value(1)), "motion0.skeleton",
          "parents[4] = 1 is not the nearest kept ancestor of joint 'LeftLeg'");
  refused(with_json(good(), "motion0.skeleton", {"parents"}, arr({-1, 0, 1})), "motion0.skeleton",
          "parents holds 3 values, expected 9");
  refused(with_json(good(), "motion0.skeleton", {"contacts", "0"}, Value(9)), "motion0.skeleton",
          "contacts[0] = 9 is outside 0..8");
  // Each motion valid on its own, but not the skeleton motion 0 has: the network is shared.
  refused(with_json(good(), "motion1.skeleton", {"contacts"}, arr({8, 5})), "motion1.skeleton",
          "differ from motion 0's");
}

TEST_CASE("model trust: the source rig's parents, channels and columns", "[model][trust]") {
  refused(with_json(good(), "motion0.rig", {"joints", "3", "first_channel"}, Value(100000)), "motion0.rig",
          "joints[3].first_channel = 100000 is outside 15..15");
  refused(with_json(good(), "motion0.rig", {"num_channels"}, Value(40)), "motion0.rig", "num_channels = 40 is outside");
  for (int64_t v : {int64_t(1000000000), int64_t(99), int64_t(3), int64_t(-1)})
    refused(with_json(good(), "motion1.rig", {"joints", "3", "parent"}, Value(v)), "motion1.rig",
            fmt::format("joints[3].parent = {} is outside 0..2", v));
  refused(with_json(good(), "motion0.rig", {"joints", "0", "parent"}, Value(0)), "motion0.rig",
          "joints[0].parent = 0: joint 0 must be the root");
  refused(with_json(good(), "motion0.rig", {"joints", "2", "channels", "0"}, Value(6)), "motion0.rig",
          "joints[2].channels[0] = 6 is outside 0..5");
  refused(with_json(good(), "motion0.rig", {"joints", "2", "channels", "1"}, Value(5)), "motion0.rig",
          "joints[2].channels repeats Zrotation");
  refused(with_json(good(), "motion0.rig", {"joints", "2", "raw_name"}, Value("Spine\n{")), "motion0.rig",
          "holds the control character 0x0a");
  refused(with_json(good(), "motion0.rig", {"joints", "2", "offset", "1"}, Value(1e300)), "motion0.rig",
          "joints[2].offset[1] = 1e+300 is not a finite number");
  refused(with_json(good(), "motion0.rig", {"collapsed"}, arr({})), "motion0.rig", "motion_root = 1 is outside 0..0");
  refused(with_json(good(), "motion0.rig", {"motion_root"}, Value(5)), "motion0.rig",
          "motion_root = 5 is outside 1..1");
  refused(with_json(good(), "motion0.rig", {"up", "0"}, Value(2.0)), "motion0.rig", "up is not a rotation matrix");
  refused(with_json(good(), "motion0.rig", {"rest_mean", "3"}, arr({1, 0, 0})), "motion0.rig",
          "rest_mean[3] holds 3 values, expected 9");
  refused(with_json(good(), "motion0.rig", {"unit_scale"}, Value(0)), "motion0.rig", "unit_scale = 0 must be > 0");
  // A missing key and a wrong type name the entry too.
  refused(with_text(good(), "motion0.rig",
                    io::json::dump(json_edited(io::json::parse(good().text("motion0.rig")), {"rest_first"}, 0,
                                               [](const Value&) { return std::nullopt; }))),
          "motion0.rig", "'rest_first' is missing");
  refused(with_json(good(), "motion0.rig", {"joints"}, Value("many")), "motion0.rig", "joints must be an array");
}

TEST_CASE("model trust: frame times a BVH reader would refuse", "[model][trust]") {
  for (double ft : {std::nan(""), 0.0, -1.0 / 30, 2.0, 1e-5, std::numeric_limits<double>::infinity()})
    refused(with_f64(good(), "motion0.frame_time", ft), "motion0.frame_time", "is outside [1e-4 s, 1 s]");
}

TEST_CASE("model trust: edited options, network configuration and tensors name the entry", "[model][trust]") {
  refused(with_json(good(), "options", {"iterations"}, Value(-5)), "options", "iterations");
  refused(with_json(good(), "options", {"cond_type"}, Value("spud")), "options", "cond_type");
  refused(with_text(good(), "options", "{\"preset\": "), "options", "line 1");
  // Valid options that no longer match the network or the motions (format 1's stored network; format 2
  // derives it, and then the weights no longer fit: tests/model/test_model_format.cpp).
  refused(with_json(good_v1(), "options", {"neighbour_dist"}, Value(1)), "network",
          "the neighbour lists are not those");
  refused(with_json(good(), "options", {"stages"}, Value(1)), "motion0.lengths", "expected int64 [1]");
  refused(with_json(good_v1(), "network", {"entities"}, Value(13)), "network", "channels = 72 is outside 78..78");
  refused(with_json(good_v1(), "network", {"neighbours", "0", "0"}, Value(99)), "network",
          "neighbours[0][0] = 99 is outside 0..11");
  refused(with_json(good_v1(), "network", {"neighbours", "0"}, arr({0})), "network",
          "the neighbour lists are not those");
  refused(with_json(good_v1(), "network", {"conditioned", "1"}, Value(true)), "network",
          "the conditioned stages differ");
  refused(with_json(good_v1(), "network", {"conditioned"}, arr({true})), "network",
          "conditioned holds 1 values, expected 2");
  refused(with_json(good_v1(), "network", {"map_channels"}, Value(7)), "network", "map_channels = 7, but");
  refused(with_json(good_v1(), "network", {"cond_norm"}, Value("batch")), "network", "differ from the options");
  refused(with_json(good_v1(), "network", {"stages"}, Value(1000)), "network", "stages = 1000 is outside 1..64");
  // Stored tensors against the recomputed pyramid and the skeleton.
  refused(with_tensor(good(), "motion0.lengths", from_indices({37, 1000000})), "motion0.lengths",
          "level 2 is 1000000; the stored 48 frames give 48");
  refused(with_tensor(good(), "motion0.lengths", from_indices({37})), "motion0.lengths", "expected int64 [2]");
  refused(with_tensor(good(), "motion1.amplitudes", from_vector({-1, 0.5}, {2}, DType::F64)), "motion1.amplitudes",
          "a_1 = -1 is outside");
  refused(with_tensor(good(), "motion0.zstar", zeros({72, 3})), "motion0.zstar", "expected float32 [72, 37]");
  refused(with_tensor(good(), "motion0.features", zeros({72, 10}, DType::F64)), "motion0.features", "holds 10 frames");
  refused(with_tensor(good(), "motion0.features", zeros({6, 48}, DType::F64)), "motion0.features", "expected (72, T)");
  refused(with_tensor(good(), "motion0.begin", from_vector({std::nan(""), 0}, {2}, DType::F64)), "motion0.begin",
          "NaN");
  refused(with_text(good(), "motion1.name", "walk"), "motion1.name", "motion 0 is also named 'walk'");
  refused(with_text(good(), "motion1.name", "ramp"), "motion1.name", "reserved word");
}

TEST_CASE("model trust: export and the foot fix refuse bad indices and unreadable values themselves",
          "[model][trust]") {
  model::Model m = model::load_model(tiny_model_file().path);
  const model::SampleResult r = model::reconstruct(m, 0);
  const model::DecodedOutput d = model::decode_output(m, r);
  io::Skeleton sk = m.motions[0].skeleton;
  const io::SourceRig& rig = m.motions[0].rig;
  io::Motion mo = d.decoded.motion;
  CHECK_NOTHROW(io::export_bvh(sk, rig, mo, {}, "o.bvh"));
  io::Skeleton bad = sk;
  bad.source_index[3] = 1000000000;
  CHECK_THROWS_WITH(io::export_bvh(bad, rig, mo, {}, "o.bvh"),
                    Contains("[export] o.bvh: source_index[3] = 1000000000"));
  bad = sk;
  bad.parents[3] = 3;
  CHECK_THROWS_WITH(io::export_bvh(bad, rig, mo, {}, "o.bvh"), Contains("joint 3 has parent 3"));
  CHECK_THROWS_WITH(model::fix_foot_contacts(bad, mo, d.decoded.contacts), Contains("[foot_fix] joint 3 has parent 3"));
  bad.parents[3] = 1000000000;
  CHECK_THROWS_WITH(model::fix_foot_contacts(bad, mo, d.decoded.contacts), Contains("[foot_fix] joint 3 has parent"));
  // A motion that diverged (huge root travel, NaN rotations) is not written as a file the reader rejects.
  io::Motion far = mo;
  far.root_positions[2].x() = 1e12;
  CHECK_THROWS_WITH(io::export_bvh(sk, rig, far, {}, "o.bvh"),
                    Contains("[export] o.bvh: frame 2") && Contains("nothing was written"));
  io::Motion nan = mo;
  nan.rotations[5].setConstant(std::nan(""));
  CHECK_THROWS_WITH(io::export_bvh(sk, rig, nan, {}, "o.bvh"), Contains("not a finite number"));
  io::Motion slow = mo;
  slow.frame_time = 0;
  CHECK_THROWS_WITH(io::export_bvh(sk, rig, slow, {}, "o.bvh"), Contains("frame time 0 s is outside"));
}

TEST_CASE("model trust: the skeleton and rig hold only their writer's keys and a known family", "[model][trust]") {
  const auto with_key = [](const std::string& entry, const std::string& key) {
    Value v = io::json::parse(good().text(entry));
    Value::Object members = v.as_object();
    members.emplace_back(key, Value(1));
    return with_text(good(), entry, io::json::dump(Value::object(members)));
  };
  refused(with_key("motion0.skeleton", "colour"), "motion0.skeleton",
          "unknown key 'colour' (expected family, names, parents, offsets, orders, source_index, contacts, "
          "contact_threshold)");
  refused(with_key("motion1.rig", "extra"), "motion1.rig", "unknown key 'extra'");
  refused(with_json(good(), "motion0.rig", {"joints", "2"},
                    [] {
                      Value j = io::json::parse(good().text("motion0.rig")).at("joints")[2];
                      Value::Object m = j.as_object();
                      m.emplace_back("weight", Value(2));
                      return Value::object(m);
                    }()),
          "motion0.rig", "joints[2]: unknown key 'weight'");
  refused(with_json(good(), "motion0.skeleton", {"family"}, Value("bogus")), "motion0.skeleton",
          "family 'bogus' is not a skeleton family");
  // A name holding a NUL is shown escaped: the message goes on past it.
  refused(with_json(good(), "motion0.rig", {"joints", "2", "raw_name"}, Value(std::string("Spi\0ne", 6))),
          "motion0.rig", "joints[2].raw_name 'Spi\\0ne' holds the control character NUL at byte 3");
  // The writer's own keys and families load (the good model is generic; every family name is known).
  CHECK_NOTHROW(model::load_model(tiny_model_file().path));
  CHECK_NOTHROW(model::load_model(tiny_model_file().path_v1));
}
