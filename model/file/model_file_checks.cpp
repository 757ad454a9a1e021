// Checked readers of the model file's JSON entries and the cross-entry checks (model/file/model_file_checks.h).
// Each field is range-checked as it is read, so nothing out of range is ever stored, cast or indexed with.
#include "model/file/model_file_checks.h"

#include <cmath>

#include "io/skeleton_family.h"
#include "model/infer/idmap.h"
#include "model/net/topology.h"

namespace sb::model::trust {

namespace {

using io::json::Value;

// |x| above this is never a real offset or translation, and the BVH reader and clip loader reject it.
constexpr double kMaxMagnitude = io::limits::kMaxMagnitude;
// Orthonormality tolerance for stored rotation matrices (they are written with shortest round-trip text).
constexpr double kRotationTolerance = 1e-6;

std::string describe(const Value& v) {
  switch (v.type()) {
    case io::json::Type::number:
      return v.number_text();
    case io::json::Type::string:
      return io::json::quote(v.as_string().size() > 40 ? v.as_string().substr(0, 40) + "..." : v.as_string());
    default:
      return io::json::type_name(v.type());
  }
}

// An object holds only the keys its writer writes: an unknown one is a file this reader does not understand.
void only_keys(const Value& o, std::initializer_list<const char*> keys, const std::string& field, const Where& w) {
  w.check(o.is_object(), "{}expected a JSON object, got {}", field.empty() ? "" : field + ": ",
          io::json::type_name(o.type()));
  for (const auto& m : o.as_object()) {
    bool known = false;
    for (const char* k : keys) known = known || m.first == k;
    w.check(known, "{}unknown key '{}' (expected {})", field.empty() ? "" : field + ": ",
            io::limits::printable(m.first), fmt::join(keys, ", "));
  }
}

const Value& member(const Value& o, const std::string& key, const Where& w) {
  w.check(o.is_object(), "expected a JSON object, got {}", io::json::type_name(o.type()));
  const Value* v = o.find(key);
  w.check(v != nullptr, "'{}' is missing", key);
  return *v;
}

const Value::Array& array(const Value& v, const std::string& field, const Where& w, size_t max_size) {
  w.check(v.is_array(), "{} must be an array, got {}", field, describe(v));
  w.check(v.size() <= max_size, "{} holds {} values, at most {}", field, v.size(), max_size);
  return v.as_array();
}

const Value::Array& array_of(const Value& v, const std::string& field, const Where& w, size_t size) {
  w.check(v.is_array(), "{} must be an array, got {}", field, describe(v));
  w.check(v.size() == size, "{} holds {} values, expected {}", field, v.size(), size);
  return v.as_array();
}

int64_t int_in(const Value& v, int64_t lo, int64_t hi, const std::string& field, const Where& w) {
  w.check(v.is_integer(), "{} must be an integer, got {}", field, describe(v));
  const int64_t x = v.as_int();
  w.check(x >= lo && x <= hi, "{} = {} is outside {}..{}", field, x, lo, hi);
  return x;
}

double finite(const Value& v, const std::string& field, const Where& w, double max_abs = kMaxMagnitude) {
  w.check(v.is_number(), "{} must be a number, got {}", field, describe(v));
  const double x = v.as_number();
  w.check(std::isfinite(x) && std::abs(x) <= max_abs, "{} = {} is not a finite number within ±{}", field, x, max_abs);
  return x;
}

const std::string& text(const Value& v, const std::string& field, const Where& w,
                        size_t max_bytes = io::limits::kMaxJointNameBytes) {
  w.check(v.is_string(), "{} must be a string, got {}", field, describe(v));
  w.check(v.as_string().size() <= max_bytes, "{} is {} bytes long, at most {}", field, v.as_string().size(), max_bytes);
  return v.as_string();
}

Eigen::Vector3d vec3(const Value& v, const std::string& field, const Where& w) {
  const auto& a = array_of(v, field, w, 3);
  return {finite(a[0], field + "[0]", w), finite(a[1], field + "[1]", w), finite(a[2], field + "[2]", w)};
}

Eigen::Matrix3d rotation(const Value& v, const std::string& field, const Where& w) {
  const auto& a = array_of(v, field, w, 9);
  Eigen::Matrix3d m;
  for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = finite(a[i], fmt::format("{}[{}]", field, i), w, 2.0);
  const double err = (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  w.check(err <= kRotationTolerance && m.determinant() > 0, "{} is not a rotation matrix (|M^T M - I| = {:.3g})", field,
          err);
  return m;
}

// Parents that form a tree in index order: joint 0 the root (-1), every other parent a lower index.
// That excludes cycles, self-parents and out-of-range parents in one rule.
std::vector<int> parents_of(const Value::Array& a, const std::string& field, const Where& w) {
  std::vector<int> p;
  for (size_t i = 0; i < a.size(); ++i) {
    const std::string f = fmt::format("{}[{}]", field, i);
    if (i == 0) {
      w.check(a[0].is_integer() && a[0].as_int() == -1, "{} = {}: joint 0 must be the root (parent -1)", f,
              describe(a[0]));
      p.push_back(-1);
    } else {
      p.push_back(static_cast<int>(int_in(a[i], 0, static_cast<int64_t>(i) - 1, f, w)));
    }
  }
  return p;
}

// A joint name the BVH writer can write and the reader reads back unchanged (io/limits.h, the rule the
// BVH reader applies): the reader takes the rest of the line, joined by single spaces, up to a '{'.
void check_bvh_name(const std::string& n, const std::string& field, const Where& w) {
  const std::string why = io::limits::joint_name_problem(n);
  w.check(why.empty(), "{} '{}' {}", field, io::limits::printable(n), why);
}

std::string strip_namespace(const std::string& n) {
  const auto p = n.rfind(':');
  return p == std::string::npos ? n : n.substr(p + 1);
}

}  // namespace

void Where::fail(const std::string& problem) const {
  // A nested message keeps its text but loses its own "[module] " tag: the entry is the context now.
  std::string p = problem;
  if (!p.empty() && p[0] == '[') {
    const auto close = p.find("] ");
    if (close != std::string::npos) p = p.substr(close + 2);
  }
  throw sb::Error(fmt::format("[model] {}: entry '{}': {}", path, entry, p));
}

io::SourceRig read_rig(const Value& o, const Where& w) {
  io::SourceRig r;
  only_keys(o,
            {"joints", "num_channels", "unit_scale", "collapsed", "motion_root", "up", "rest_first", "rest_mean",
             "rest_translation"},
            "", w);
  const auto& joints = array(member(o, "joints", w), "joints", w, kMaxSourceJoints);
  w.check(!joints.empty(), "the rig has no joints");
  int column = 0;
  std::vector<int> depth;  // joints above each, itself included (the BVH reader's nesting bound)
  for (size_t i = 0; i < joints.size(); ++i) {
    const Value& jo = joints[i];
    const std::string f = fmt::format("joints[{}]", i);
    only_keys(jo, {"raw_name", "name", "parent", "offset", "channels", "end_sites", "first_channel", "scene_rest"}, f,
              w);
    io::BvhJoint j;
    j.raw_name = text(member(jo, "raw_name", w), f + ".raw_name", w);
    check_bvh_name(j.raw_name, f + ".raw_name", w);
    j.name = text(member(jo, "name", w), f + ".name", w);
    w.check(j.name == strip_namespace(j.raw_name), "{}.name '{}' is not raw_name '{}' without its namespace", f, j.name,
            j.raw_name);
    const Value& pv = member(jo, "parent", w);
    if (i == 0) {
      w.check(pv.is_integer() && pv.as_int() == -1, "{}.parent = {}: joint 0 must be the root (parent -1)", f,
              describe(pv));
      j.parent = -1;
    } else {
      j.parent = static_cast<int>(int_in(pv, 0, static_cast<int64_t>(i) - 1, f + ".parent", w));
    }
    depth.push_back(j.parent < 0 ? 1 : depth[j.parent] + 1);
    w.check(depth.back() <= io::limits::kMaxDepth, "{} is nested {} joints deep, at most {}", f, depth.back(),
            io::limits::kMaxDepth);
    j.offset = vec3(member(jo, "offset", w), f + ".offset", w);
    if (const Value* sr = jo.find("scene_rest")) j.scene_rest = rotation(*sr, f + ".scene_rest", w);
    int seen = 0;
    const auto& ch = array(member(jo, "channels", w), f + ".channels", w, 6);
    for (size_t c = 0; c < ch.size(); ++c) {
      const int v = static_cast<int>(int_in(ch[c], 0, 5, fmt::format("{}.channels[{}]", f, c), w));
      w.check(!(seen & (1 << v)), "{}.channels repeats {}", f, io::channel_name(static_cast<io::ChannelType>(v)));
      seen |= 1 << v;
      j.channels.push_back(static_cast<io::ChannelType>(v));
    }
    const auto& es = array(member(jo, "end_sites", w), f + ".end_sites", w, io::limits::kMaxEndSites);
    for (size_t e = 0; e < es.size(); ++e) j.end_sites.push_back(vec3(es[e], fmt::format("{}.end_sites[{}]", f, e), w));
    // The columns follow from the channel lists (BvhSkeleton::assign_columns): a stored one that differs
    // would make export write outside a frame line.
    j.first_channel = static_cast<int>(int_in(member(jo, "first_channel", w), column, column, f + ".first_channel", w));
    column += static_cast<int>(j.channels.size());
    r.bvh.joints.push_back(std::move(j));
  }
  r.bvh.num_channels = static_cast<int>(int_in(member(o, "num_channels", w), column, column, "num_channels", w));
  const int N = static_cast<int>(r.bvh.joints.size());
  r.unit_scale = finite(member(o, "unit_scale", w), "unit_scale", w);
  w.check(r.unit_scale > 0, "unit_scale = {} must be > 0", r.unit_scale);
  // Collapsed static roots are the chain 0, 1, ..., r - 1 above the motion root r (io/clip.cpp).
  const auto& col = array(member(o, "collapsed", w), "collapsed", w, static_cast<size_t>(N) - 1);
  for (size_t c = 0; c < col.size(); ++c)
    r.collapsed.push_back(static_cast<int>(
        int_in(col[c], static_cast<int64_t>(c), static_cast<int64_t>(c), fmt::format("collapsed[{}]", c), w)));
  const int64_t nc = static_cast<int64_t>(col.size());
  r.motion_root = static_cast<int>(int_in(member(o, "motion_root", w), nc, nc, "motion_root", w));
  r.up = rotation(member(o, "up", w), "up", w);
  const auto& rf = array_of(member(o, "rest_first", w), "rest_first", w, N);
  const auto& rm = array_of(member(o, "rest_mean", w), "rest_mean", w, N);
  const auto& rt = array_of(member(o, "rest_translation", w), "rest_translation", w, N);
  for (int i = 0; i < N; ++i) {
    r.rest_first.push_back(rotation(rf[i], fmt::format("rest_first[{}]", i), w));
    r.rest_mean.push_back(rotation(rm[i], fmt::format("rest_mean[{}]", i), w));
    r.rest_translation.push_back(vec3(rt[i], fmt::format("rest_translation[{}]", i), w));
  }
  return r;
}

io::Skeleton read_skeleton(const Value& o, const io::SourceRig& rig, const Where& w) {
  io::Skeleton sk;
  only_keys(o, {"family", "names", "parents", "offsets", "orders", "source_index", "contacts", "contact_threshold"}, "",
            w);
  sk.family = text(member(o, "family", w), "family", w, 256);
  // What the clip loader writes: a family of SPEC §2, "generic" or "custom" (an explicit joint list).
  w.check(sk.family == "generic" || sk.family == "custom" || io::find_family(sk.family) != nullptr,
          "family '{}' is not a skeleton family (generic, custom or one of io/skeleton_family.h's)",
          io::limits::printable(sk.family));
  const auto& names = array(member(o, "names", w), "names", w, kMaxJoints);
  const size_t J = names.size();
  w.check(J >= 1, "the skeleton has no joints");
  for (size_t j = 0; j < J; ++j) sk.names.push_back(text(names[j], fmt::format("names[{}]", j), w));
  sk.parents = parents_of(array_of(member(o, "parents", w), "parents", w, J), "parents", w);
  const auto& off = array_of(member(o, "offsets", w), "offsets", w, J);
  for (size_t j = 0; j < J; ++j) sk.offsets.push_back(vec3(off[j], fmt::format("offsets[{}]", j), w));
  const auto& ord = array_of(member(o, "orders", w), "orders", w, J);
  for (size_t j = 0; j < J; ++j)
    sk.orders.push_back(
        within(w, [&] { return io::EulerOrder::parse(text(ord[j], fmt::format("orders[{}]", j), w, 3)); }));
  const int N = static_cast<int>(rig.bvh.joints.size());
  const auto& src = array_of(member(o, "source_index", w), "source_index", w, J);
  std::vector<int> model_of(N, -1);
  for (size_t j = 0; j < J; ++j) {
    const std::string f = fmt::format("source_index[{}]", j);
    const int s = static_cast<int>(int_in(src[j], 0, N - 1, f, w));
    w.check(model_of[s] < 0, "{} = {} is also source_index[{}]", f, s, model_of[s]);
    model_of[s] = static_cast<int>(j);
    sk.source_index.push_back(s);
    const io::BvhJoint& sj = rig.bvh.joints[s];
    w.check(sk.names[j] == sj.name, "names[{}] '{}' is not the name of its source joint {} ('{}')", j, sk.names[j], s,
            sj.name);
    w.check(sk.orders[j] == sj.rotation_order(), "orders[{}] {} is not its source joint's order {}", j,
            sk.orders[j].name(), sj.rotation_order().name());
  }
  w.check(sk.source_index[0] == rig.motion_root, "source_index[0] = {}: the root must be the rig's motion root {}",
          sk.source_index[0], rig.motion_root);
  // Each kept parent is the nearest kept ancestor of its joint in the source rig.
  for (size_t j = 1; j < J; ++j) {
    int a = rig.bvh.joints[sk.source_index[j]].parent;
    while (a >= 0 && model_of[a] < 0) a = rig.bvh.joints[a].parent;
    w.check(a >= 0 && model_of[a] == sk.parents[j],
            "parents[{}] = {} is not the nearest kept ancestor of joint '{}' in the source rig", j, sk.parents[j],
            sk.names[j]);
  }
  const auto& con = array(member(o, "contacts", w), "contacts", w, kMaxContacts);
  for (size_t c = 0; c < con.size(); ++c)
    sk.contacts.push_back(
        static_cast<int>(int_in(con[c], 0, static_cast<int64_t>(J) - 1, fmt::format("contacts[{}]", c), w)));
  sk.contact_threshold = finite(member(o, "contact_threshold", w), "contact_threshold", w);
  w.check(sk.contact_threshold >= 0, "contact_threshold = {} must be >= 0", sk.contact_threshold);
  return sk;
}

StoredNetwork read_network(const Value& o, const Where& w) {
  StoredNetwork n;
  GanConfig& c = n.shape;
  c.entities = int_in(member(o, "entities", w), 2, kMaxJoints + kMaxContacts + 1, "entities", w);
  c.channels = int_in(member(o, "channels", w), 6 * c.entities, 6 * c.entities, "channels", w);
  c.map_channels = int_in(member(o, "map_channels", w), 1, int64_t(1) << 20, "map_channels", w);
  c.stages = static_cast<int>(int_in(member(o, "stages", w), 1, kMaxStages, "stages", w));
  const auto& nb = array_of(member(o, "neighbours", w), "neighbours", w, static_cast<size_t>(c.entities));
  for (size_t e = 0; e < nb.size(); ++e) {
    const std::string f = fmt::format("neighbours[{}]", e);
    const auto& row = array(nb[e], f, w, static_cast<size_t>(c.entities));
    std::vector<int> r;
    for (size_t i = 0; i < row.size(); ++i)
      r.push_back(static_cast<int>(int_in(row[i], 0, c.entities - 1, fmt::format("{}[{}]", f, i), w)));
    c.neighbours.push_back(std::move(r));
  }
  const auto& cond = array_of(member(o, "conditioned", w), "conditioned", w, static_cast<size_t>(c.stages));
  for (size_t s = 0; s < cond.size(); ++s) {
    w.check(cond[s].is_bool(), "conditioned[{}] must be true or false, got {}", s, describe(cond[s]));
    c.conditioned.push_back(cond[s].as_bool());
  }
  n.cond_type = text(member(o, "cond_type", w), "cond_type", w, 64);
  n.cond_norm = text(member(o, "cond_norm", w), "cond_norm", w, 64);
  n.cond_position = text(member(o, "cond_position", w), "cond_position", w, 64);
  return n;
}

void check_stored_network(const StoredNetwork& stored, const GanConfig& derived, const io::Skeleton& sk,
                          const Options& opt, int64_t K, const Where& w) {
  const GanConfig& cfg = stored.shape;
  w.check(cfg.entities == derived.entities, "entities = {}, but the skeleton has {} joints and {} contacts (E = {})",
          cfg.entities, sk.num_joints(), sk.num_contacts(), derived.entities);
  w.check(cfg.stages == derived.stages, "stages = {}, but the stored motions and options give S = {}", cfg.stages,
          derived.stages);
  w.check(cfg.neighbours == derived.neighbours,
          "the neighbour lists are not those of the skeleton with neighbour_dist = {}, enforce_contact = {}",
          opt.str("neighbour_dist"), opt.str("enforce_contact"));
  w.check(cfg.map_channels == derived.map_channels, "map_channels = {}, but id_encoding {} for {} motions gives {}",
          cfg.map_channels, opt.str("id_encoding"), K, derived.map_channels);
  w.check(cfg.conditioned == derived.conditioned, "the conditioned stages differ from cond_stages = {}",
          opt.str("cond_stages"));
  // Format 1 wrote these three as the options' own text, so the text is what must agree.
  w.check(stored.cond_type == opt.str("cond_type") && stored.cond_norm == opt.str("cond_norm") &&
              stored.cond_position == opt.str("cond_position"),
          "cond_type / cond_norm / cond_position ({} / {} / {}) differ from the options ({} / {} / {})",
          stored.cond_type, stored.cond_norm, stored.cond_position, opt.str("cond_type"), opt.str("cond_norm"),
          opt.str("cond_position"));
}

void check_network_size(const GanConfig& cfg, uint64_t stored_elements, const Where& w) {
  // Size: the dense weights the networks are built with, and the masked entries the file must hold.
  int64_t dense = 0, masked = 0;
  auto add = [&](const StackWidths& wd, int64_t k, int64_t times) {
    for (const Topology& t : stack_topologies(cfg.neighbours, wd, k)) {
      dense += times * t->cout() * t->cin() * t->ksize;
      masked += times * t->masked_weights();
    }
  };
  int64_t conditioned = 0;
  for (bool b : cfg.conditioned) conditioned += b ? 1 : 0;
  within(w, [&] {
    add(generator_widths(cfg.entities, cfg.channels), 5, cfg.stages);
    add(critic_widths(cfg.entities, cfg.channels), 5, cfg.stages);
    add(modulation_widths(cfg.entities, cfg.map_channels, cfg.channels),
        cfg.settings.cond_type == Modulation::film ? 1 : 5, 2 * conditioned);
  });
  w.check(dense <= kMaxDenseWeights, "the networks would hold {} dense weights, at most {}", dense, kMaxDenseWeights);
  w.check(static_cast<uint64_t>(masked) <= stored_elements,
          "the networks need {} stored weights, but the file's net.* entries hold {}", masked, stored_elements);
}

void check_frame_time(double ft, const Where& w) {
  w.check(std::isfinite(ft) && ft >= 1e-4 && ft <= 1.0,
          "frame time {} s is outside [1e-4 s, 1 s] (what a BVH file may say)", ft);
}

void check_progress(int64_t group, int64_t iteration, int64_t finished, int64_t groups, int64_t iterations,
                    const std::string& path) {
  Where w{path, "train.finished"};
  w.check(finished == 0 || finished == 1, "{} must be 0 or 1", finished);
  if (finished == 1) {
    Where{path, "train.group"}.check(group == groups, "{} must be {} (the group count) once training is finished",
                                     group, groups);
    Where{path, "train.iteration"}.check(iteration == 0, "{} must be 0 once training is finished", iteration);
  } else {
    Where{path, "train.group"}.check(group >= 0 && group < groups, "{} is outside 0..{}", group, groups - 1);
    Where{path, "train.iteration"}.check(iteration >= 0 && iteration <= iterations, "{} is outside 0..{}", iteration,
                                         iterations);
  }
}

}  // namespace sb::model::trust
