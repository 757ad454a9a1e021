// Shared by the model-file trust and fuzz tests: a tiny model built from a synthetic clip written here
// (no shared data needed, so it runs under the sanitizers too), entry-level edits of a model file that
// keep it well-formed (the CRC-64 re-sealed, as a crafted file would be), JSON edits by path, and the
// in-process use of a model the way generate / blend / reconstruct use it, ending in a BVH that must read
// back.
#pragma once
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "io/atomic_file.h"
#include "io/bvh.h"
#include "io/checkpoint.h"
#include "io/json.h"
#include "model/config/settings.h"
#include "model/file/model_file.h"
#include "model/infer/foot_fix.h"
#include "model/infer/sampler.h"
#include "model/train/trainer.h"
#include "model/train/training_set.h"
#include "support/cli.h"
#include "tools/clip_arg.h"

namespace sb::test {

// A static "Reference" root (collapsed on load) above Hips, a spine with a constant leaf (dropped by the
// generic family), two legs with feet (the contacts): 11 source joints, 9 kept, 2 contacts, E = 12.
inline std::string synthetic_bvh(int frames, double phase) {
  std::string s =
      "HIERARCHY\nROOT Reference\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
      "Yrotation\n"
      " JOINT Hips\n {\n  OFFSET 0 90 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "  JOINT Spine\n  {\n   OFFSET 0 10 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "   JOINT Head\n   {\n    OFFSET 0 30 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "    JOINT HeadTip\n    {\n     OFFSET 0 10 0\n     CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "     End Site\n     {\n      OFFSET 0 5 0\n     }\n    }\n   }\n  }\n";
  for (const char* side : {"Left", "Right"}) {
    const char* x = side[0] == 'L' ? "10" : "-10";
    s += fmt::format(
        "  JOINT {0}UpLeg\n  {{\n   OFFSET {1} 0 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
        "   JOINT {0}Leg\n   {{\n    OFFSET 0 -40 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
        "    JOINT {0}Foot\n    {{\n     OFFSET 0 -45 0\n     CHANNELS 3 Zrotation Xrotation Yrotation\n"
        "     End Site\n     {{\n      OFFSET 0 -5 10\n     }}\n    }}\n   }}\n  }}\n",
        side, x);
  }
  s += fmt::format(" }}\n}}\nMOTION\nFrames: {}\nFrame Time: 0.0333333\n", frames);
  for (int t = 0; t < frames; ++t) {
    const double a = 0.2 * t + phase;
    std::vector<double> v{
        0, 0, 0, 0, 0, 0, 2.0 * t, 90 + 2 * std::sin(a), 0, 3 * std::sin(a), 2 * std::cos(a), 5 * std::sin(0.5 * a)};
    for (int j = 0; j < 2; ++j) v.insert(v.end(), {4 * std::sin(a + j), 3 * std::cos(a + j), 2 * std::sin(a - j)});
    v.insert(v.end(), {0, 0, 0});  // HeadTip: constant
    for (int leg = 0; leg < 2; ++leg) {
      const double b = a + leg * 3.14159;
      v.insert(v.end(), {2 * std::sin(b), 25 * std::sin(b), 1 * std::cos(b), 1, 20 * std::max(0.0, std::sin(b)), 0, 0,
                         10 * std::cos(b), 0});
    }
    for (size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{:.4f}", i ? " " : "", v[i]);
    s += "\n";
  }
  return s;
}

// Options for a model that builds in well under a second: 2 stages of one group each, 1 iteration, a
// short foot-fix IK (stored with the model, so every blend of it uses it).
inline model::Options tiny_options() {
  model::Options o = model::Options::preset("quick");
  o.set("iterations", "1");
  o.set("stages", "2");
  o.set("group_size", "1");
  o.set("critic_steps", "1");
  o.set("foot_fix_iters", "10");
  return o;
}

struct TinyModelFile {
  std::string dir, path;           // path: the model (two synthetic clips)
  std::string path_v1;             // the same model written in format 1 (with the "network" entry)
  std::vector<std::string> clips;  // the clip files, for a Trainer that --resume would build
};

inline std::vector<model::MotionData> tiny_motions(const TinyModelFile& f, const model::Options& o) {
  std::vector<model::ClipSource> a;
  for (const auto& c : f.clips) a.push_back(cli::parse_clip_arg(c));
  return model::load_training_motions(a, o, false);
}

// Built once per test process. The last stage's contact biases are raised so the output has contact
// frames (an untrained network never predicts one) and the foot fix has work to do.
inline const TinyModelFile& tiny_model_file() {
  static const TinyModelFile m = [] {
    TinyModelFile t;
    t.dir = temp_dir();
    for (int k = 0; k < 2; ++k) {
      t.clips.push_back(t.dir + (k ? "/jog.bvh" : "/walk.bvh"));
      io::write_file_atomic(t.clips.back(), synthetic_bvh(48 - 6 * k, 0.7 * k));
    }
    t.path = t.dir + "/tiny.skb";
    const model::Options o = tiny_options();
    model::Trainer tr(tiny_motions(t, o), o);
    const io::Skeleton& sk = tr.motions()[0].clip.skeleton;
    REQUIRE(sk.num_contacts() == 2);
    const Tensor& b = tr.gan().stage(tr.gan().stages() - 1).G.layers.back().b;
    std::vector<double> v = b.to_vector();
    for (int c = 0; c < sk.num_contacts(); ++c) v[6 * (sk.num_joints() + c)] += 4.0;
    b.copy_(from_vector(v, b.shape(), b.dtype()));
    model::save_model(t.path, tr);
    t.path_v1 = t.dir + "/tiny_v1.skb";
    model::save_model(t.path_v1, tr, 1);
    return t;
  }();
  return m;
}

// ---- edits -----------------------------------------------------------------------------------------

// A copy of `ck` with entry `name` replaced by whatever `put` adds under that name (or removed when
// `put` adds nothing), the order of the others kept. to_bytes() re-seals the CRC-64.
inline io::Checkpoint with_entry(const io::Checkpoint& ck, const std::string& name,
                                 const std::function<void(io::Checkpoint&)>& put) {
  io::Checkpoint out(ck.kind());
  for (const auto& n : ck.names()) {
    if (n == name) {
      put(out);
      continue;
    }
    switch (ck.type(n)) {
      case io::EntryType::Tensor:
        out.put_tensor(n, ck.tensor(n));
        break;
      case io::EntryType::Text:
        out.put_text(n, ck.text(n));
        break;
      case io::EntryType::I64:
        out.put_i64(n, ck.i64(n));
        break;
      case io::EntryType::F64:
        out.put_f64(n, ck.f64(n));
        break;
    }
  }
  return out;
}
inline io::Checkpoint with_i64(const io::Checkpoint& ck, const std::string& name, int64_t v) {
  return with_entry(ck, name, [&](io::Checkpoint& o) { o.put_i64(name, v); });
}
inline io::Checkpoint with_f64(const io::Checkpoint& ck, const std::string& name, double v) {
  return with_entry(ck, name, [&](io::Checkpoint& o) { o.put_f64(name, v); });
}
inline io::Checkpoint with_text(const io::Checkpoint& ck, const std::string& name, const std::string& v) {
  return with_entry(ck, name, [&](io::Checkpoint& o) { o.put_text(name, v); });
}
inline io::Checkpoint with_tensor(const io::Checkpoint& ck, const std::string& name, const Tensor& v) {
  return with_entry(ck, name, [&](io::Checkpoint& o) { o.put_tensor(name, v); });
}

// `v` with the value at `path` (object keys, or array indices as decimal text) replaced by f(old value);
// f returning nullopt removes it.
using JsonEdit = std::function<std::optional<io::json::Value>(const io::json::Value&)>;
inline io::json::Value json_edited(const io::json::Value& v, const std::vector<std::string>& path, size_t at,
                                   const JsonEdit& f) {
  using io::json::Value;
  if (v.is_object()) {
    Value::Object members;
    for (const auto& [k, x] : v.as_object()) {
      if (at < path.size() && k == path[at]) {
        if (at + 1 == path.size()) {
          auto r = f(x);
          if (r) members.emplace_back(k, *r);
        } else {
          members.emplace_back(k, json_edited(x, path, at + 1, f));
        }
      } else {
        members.emplace_back(k, x);
      }
    }
    return Value::object(members);
  }
  if (v.is_array()) {
    Value::Array items;
    for (size_t i = 0; i < v.size(); ++i) {
      if (at < path.size() && std::to_string(i) == path[at]) {
        if (at + 1 == path.size()) {
          auto r = f(v[i]);
          if (r) items.push_back(*r);
        } else {
          items.push_back(json_edited(v[i], path, at + 1, f));
        }
      } else {
        items.push_back(v[i]);
      }
    }
    return Value::array(items);
  }
  return v;
}
inline io::Checkpoint with_json(const io::Checkpoint& ck, const std::string& name, const std::vector<std::string>& path,
                                const io::json::Value& v) {
  const io::json::Value e =
      json_edited(io::json::parse(ck.text(name)), path, 0, [&](const io::json::Value&) { return v; });
  return with_text(ck, name, io::json::dump(e));
}

inline void write_model(const std::string& path, const io::Checkpoint& ck) {
  const std::vector<uint8_t> b = ck.to_bytes();
  std::FILE* f = std::fopen(path.c_str(), "wb");
  REQUIRE(f != nullptr);
  REQUIRE(std::fwrite(b.data(), 1, b.size(), f) == b.size());
  REQUIRE(std::fclose(f) == 0);
}

// ---- use -------------------------------------------------------------------------------------------

// What the inference verbs do after loading, in process: decode, foot-fix (per the stored options),
// export and format; the text must then read back with the strict BVH reader.
inline void write_and_reread(model::Model& m, const model::SampleResult& r, const std::string& out) {
  const model::DecodedOutput d = model::decode_output(m, r);
  io::Motion motion = d.decoded.motion;
  const model::Settings st(m.options);
  if (st.foot_fix)
    motion = model::fix_foot_contacts(m.motions[d.skeleton_motion].skeleton, d.decoded.motion, d.decoded.contacts,
                                      st.foot_fix_options())
                 .motion;
  const std::string text = io::format_bvh(model::export_output(m, d, motion, out));
  const io::BvhData back = io::parse_bvh(text, out);
  CHECK(back.frames == static_cast<int>(r.features.cols()));
}

// generate (motion 0, seed 1), blend (every motion in turn with ramps) and reconstruct (every motion).
inline void use_model(model::Model& m, const std::string& out) {
  const model::MapContext ctx = model::map_context(m);
  write_and_reread(m, model::sample(m, model::read_map_argument("0:40", ctx), 1), out);
  std::string spec;
  for (int k = 0; k < m.K(); ++k) spec += fmt::format("{}{}:30", k ? ",ramp:8," : "", k);
  write_and_reread(m, model::sample(m, model::read_map_argument(spec, ctx), 2), out);
  for (int k = 0; k < m.K(); ++k) write_and_reread(m, model::reconstruct(m, k), out);
}

}  // namespace sb::test
