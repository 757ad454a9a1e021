// Model file writer and readers (model/file/model_file.h) on top of the io/checkpoint container.
#include "model/file/model_file.h"

#include <unordered_map>

#include "io/checkpoint.h"
#include "io/json.h"
#include "io/pyramid.h"
#include "model/file/model_file_checks.h"
#include "model/infer/idmap.h"
#include "model/net/network_config.h"
#include "model/net/topology.h"

namespace sb::model {

namespace {

using io::json::Value;

Value vec3(const Eigen::Vector3d& v) { return Value::array({v.x(), v.y(), v.z()}); }
Value mat3(const Eigen::Matrix3d& m) {
  Value a = Value::array();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) a.push(m(i, j));
  return a;
}
template <class T>
Value ints(const std::vector<T>& xs) {
  Value a = Value::array();
  for (auto x : xs) a.push(static_cast<int64_t>(x));
  return a;
}
Value skeleton_json(const io::Skeleton& sk) {
  Value o = Value::object();
  o.set("family", sk.family);
  Value names = Value::array(), offsets = Value::array(), orders = Value::array();
  for (auto& n : sk.names) names.push(n);
  for (auto& v : sk.offsets) offsets.push(vec3(v));
  for (auto& e : sk.orders) orders.push(e.name());
  o.set("names", names);
  o.set("parents", ints(sk.parents));
  o.set("offsets", offsets);
  o.set("orders", orders);
  o.set("source_index", ints(sk.source_index));
  o.set("contacts", ints(sk.contacts));
  o.set("contact_threshold", sk.contact_threshold);
  return o;
}

Value rig_json(const io::SourceRig& r) {
  Value o = Value::object();
  Value joints = Value::array();
  for (auto& j : r.bvh.joints) {
    Value jo = Value::object();
    jo.set("raw_name", j.raw_name);
    jo.set("name", j.name);
    jo.set("parent", static_cast<int64_t>(j.parent));
    jo.set("offset", vec3(j.offset));
    Value ch = Value::array();
    for (auto c : j.channels) ch.push(static_cast<int64_t>(c));
    jo.set("channels", ch);
    Value es = Value::array();
    for (auto& e : j.end_sites) es.push(vec3(e));
    jo.set("end_sites", es);
    jo.set("first_channel", static_cast<int64_t>(j.first_channel));
    // Scene sources only (a BVH rig's identity is left out, so its entry is unchanged).
    if (!j.scene_rest.isIdentity(0)) jo.set("scene_rest", mat3(j.scene_rest));
    joints.push(jo);
  }
  o.set("joints", joints);
  o.set("num_channels", static_cast<int64_t>(r.bvh.num_channels));
  o.set("unit_scale", r.unit_scale);
  o.set("collapsed", ints(r.collapsed));
  o.set("motion_root", static_cast<int64_t>(r.motion_root));
  o.set("up", mat3(r.up));
  Value rf = Value::array(), rm = Value::array(), rt = Value::array();
  for (auto& m : r.rest_first) rf.push(mat3(m));
  for (auto& m : r.rest_mean) rm.push(mat3(m));
  for (auto& v : r.rest_translation) rt.push(vec3(v));
  o.set("rest_first", rf);
  o.set("rest_mean", rm);
  o.set("rest_translation", rt);
  return o;
}

// Format 1's "network" entry (written only by save_model(..., 1), which the tests keep to prove such files
// still load; the modulation settings are the options' text, as format 1 wrote them).
Value config_json(const GanConfig& c, const Options& opts) {
  Value o = Value::object();
  o.set("entities", c.entities);
  o.set("channels", c.channels);
  o.set("map_channels", c.map_channels);
  o.set("stages", static_cast<int64_t>(c.stages));
  Value nb = Value::array();
  for (auto& row : c.neighbours) nb.push(ints(row));
  o.set("neighbours", nb);
  Value cond = Value::array();
  for (bool b : c.conditioned) cond.push(b);
  o.set("conditioned", cond);
  o.set("cond_type", opts.str("cond_type"));
  o.set("cond_norm", opts.str("cond_norm"));
  o.set("cond_position", opts.str("cond_position"));
  return o;
}

Tensor matrix_tensor(const Eigen::MatrixXd& m) {
  std::vector<double> v(static_cast<size_t>(m.size()));
  for (int64_t r = 0; r < m.rows(); ++r)
    for (int64_t c = 0; c < m.cols(); ++c) v[r * m.cols() + c] = m(r, c);
  return from_vector(v, {m.rows(), m.cols()}, DType::F64);
}
Eigen::MatrixXd tensor_matrix(const Tensor& t) {
  SB_CHECK(t.dim() == 2, "[model] expected a matrix, got {}", t.describe());
  auto v = t.to_vector();
  Eigen::MatrixXd m(t.size(0), t.size(1));
  for (int64_t r = 0; r < m.rows(); ++r)
    for (int64_t c = 0; c < m.cols(); ++c) m(r, c) = v[r * m.cols() + c];
  return m;
}

// Conv weights are stored as their masked entries only (the mask follows from the stored topology):
// about a fifth of the dense size for skeleton convs.
// The flat indices of the mask's entries in row-major (cout, cin, k) order, straight from the CSR lists
// (sorted per output entity) rather than by scanning a dense mask: a load unpacks every weight.
Tensor mask_index(const Topology& topo) {
  const ConvTopology& t = *topo;
  std::vector<int64_t> idx;
  idx.reserve(static_cast<size_t>(t.masked_weights()));
  const int64_t cin = t.cin(), k = t.ksize;
  for (int64_t eo = 0; eo < t.entities_out; ++eo)
    for (int64_t a = 0; a < t.cout_per; ++a) {
      const int64_t row = (eo * t.cout_per + a) * cin;
      for (int32_t p = t.nbr_ptr[eo]; p < t.nbr_ptr[eo + 1]; ++p)
        for (int64_t b = 0; b < t.cin_per; ++b)
          for (int64_t q = 0; q < k; ++q) idx.push_back((row + t.nbr_idx[p] * t.cin_per + b) * k + q);
    }
  return from_indices(idx);
}
Tensor pack(const Tensor& w, const Topology& topo) {
  if (!topo) return w;
  return ops::index_select(ops::reshape(w.detach().contiguous(), {-1}), 0, mask_index(topo));
}
Tensor unpack(const Tensor& packed, const Shape& shape, const Topology& topo) {
  if (!topo) return packed;
  return ops::reshape(ops::index_add(packed, 0, mask_index(topo), shape_numel(shape)), shape);
}

void check_finite(const Tensor& t, const std::string& name, const std::string& path) {
  if (t.dtype() == DType::I64) return;
  for (double v : t.to_vector())
    SB_CHECK(std::isfinite(v), "[model] {}: entry '{}': holds NaN/Inf; the file is damaged", path, name);
}

// A stored tensor of the expected dtype and shape, finite unless integer.
Tensor stored_tensor(const io::Checkpoint& ck, const std::string& name, DType dtype, const Shape& shape,
                     const std::string& path) {
  Tensor t = ck.tensor(name);
  trust::Where{path, name}.check(t.dtype() == dtype && t.shape() == shape, "is {}, expected {} {}", t.describe(),
                                 dtype_name(dtype), shape_str(shape));
  check_finite(t, name, path);
  return t;
}

io::json::Value stored_json(const io::Checkpoint& ck, const std::string& name, const std::string& path) {
  const std::string& text = ck.text(name);
  return trust::within(trust::Where{path, name}, [&] { return io::json::parse(text); });
}

Options stored_options(const io::Checkpoint& ck, const std::string& path) {
  const std::string& text = ck.text("options");
  return trust::within(trust::Where{path, "options"}, [&] { return Options::from_json(text, true); });
}

// The file's contents common to inference and resume (from a file, or a file image in memory).
io::Checkpoint checked(io::Checkpoint ck, const std::string& path) {
  ck.require_kind("model");
  const int64_t v = ck.i64("model.version");
  SB_CHECK(v >= 1 && v <= kModelVersion, "[model] {}: model version {} is newer than this skelblend reads ({})", path,
           v, kModelVersion);
  return ck;
}

io::Checkpoint read_checked(const std::string& path) { return checked(io::Checkpoint::load(path), path); }

// Loads the stored network tensors into `gan`, checking names, dtypes, shapes and values. A training
// build's tensors are overwritten in place (they stay the optimizer's leaves, on its device); an
// inference build's empty slots take the unpacked tensors as they are. The critics of an inference build
// are checked by dtype and shape only: nothing reads their values (sampling never runs D_s), and their
// bytes are covered by the whole-file CRC-64 that Checkpoint verified before anything was parsed.
void load_weights(const io::Checkpoint& ck, Gan& gan, const std::string& path) {
  for (const Gan::Slot& sl : gan.slots()) {
    const std::string key = "net." + sl.name;
    const Shape want = sl.topo ? Shape{sl.topo->masked_weights()} : sl.shape;
    const DType dtype = sl.tensor->defined() ? sl.tensor->dtype() : gan.config().dtype;
    if (sl.critic && !gan.has_critics()) {
      const Shape& shape = ck.tensor_shape(key);
      const DType stored = ck.tensor_dtype(key);
      SB_CHECK(shape == want && stored == dtype, "[model] {}: entry '{}' is {}{}, expected {} {}", path, key,
               dtype_name(stored), shape_str(shape), dtype_name(dtype), shape_str(want));
      continue;
    }
    Tensor v = ck.tensor(key);
    SB_CHECK(v.shape() == want && v.dtype() == dtype, "[model] {}: entry '{}' is {}, expected {} {}", path, key,
             v.describe(), dtype_name(dtype), shape_str(want));
    check_finite(v, key, path);
    if (sl.name.size() > 12 && sl.name.compare(sl.name.size() - 12, 12, ".running_var") == 0)
      for (double x : v.to_vector()) trust::Where{path, key}.check(x >= 0, "holds a negative variance {}", x);
    Tensor dense = unpack(v, sl.shape, sl.topo);
    if (sl.tensor->defined())
      sl.tensor->copy_(dense);
    else
      *sl.tensor = dense;
  }
}

// Elements of every "net.*" tensor: the stored weights a network configuration must fit in.
uint64_t stored_network_elements(const io::Checkpoint& ck) {
  uint64_t n = 0;
  for (const auto& name : ck.names())
    if (name.rfind("net.", 0) == 0 && ck.type(name) == io::EntryType::Tensor) {
      uint64_t e = 1;
      for (int64_t d : ck.tensor_shape(name)) e *= static_cast<uint64_t>(d);
      n += e;
    }
  return n;
}

int64_t group_count(const Settings& st, int S) { return (S + st.group_size - 1) / st.group_size; }

// One motion's own entries, each checked on its own and against the others of that motion.
TrainedMotion read_motion(const io::Checkpoint& ck, int64_t k, const std::string& path) {
  const std::string p = fmt::format("motion{}.", k);
  TrainedMotion t;
  t.name = ck.text(p + "name");
  trust::Where{path, p + "name"}.check(t.name.size() <= io::limits::kMaxClipNameBytes,
                                       "the clip name is {} bytes long, at most {}", t.name.size(),
                                       io::limits::kMaxClipNameBytes);
  t.rig = trust::read_rig(stored_json(ck, p + "rig", path), {path, p + "rig"});
  t.skeleton = trust::read_skeleton(stored_json(ck, p + "skeleton", path), t.rig, {path, p + "skeleton"});
  auto b = stored_tensor(ck, p + "begin", DType::F64, {2}, path).to_vector();
  t.begin = {b[0], b[1]};
  t.frame_time = ck.f64(p + "frame_time");
  trust::check_frame_time(t.frame_time, {path, p + "frame_time"});
  const Shape& fs = ck.tensor_shape(p + "features");
  trust::Where wf{path, p + "features"};
  wf.check(fs.size() == 2 && fs[0] == t.skeleton.num_channels(),
           "is {}, expected ({}, T): C = 6 (J + n_c + 1) for the stored skeleton", shape_str(fs),
           t.skeleton.num_channels());
  wf.check(fs[1] >= 15 && fs[1] <= (int64_t(1) << 30), "holds {} frames; a trained clip has at least 15", fs[1]);
  t.features = tensor_matrix(stored_tensor(ck, p + "features", DType::F64, fs, path));
  return t;
}

}  // namespace

std::vector<std::string> Model::names() const {
  std::vector<std::string> n;
  for (auto& m : motions) n.push_back(m.name);
  return n;
}

void save_model(const std::string& path, Trainer& tr, int64_t version) {
  NoGradGuard ng;
  SB_CHECK(version == 1 || version == kModelVersion, "[model] {}: cannot write model format {} (1 or {})", path,
           version, kModelVersion);
  io::Checkpoint ck("model");
  ck.put_i64("model.version", version);
  ck.put_text("options", tr.options().to_json());
  if (version == 1) ck.put_text("network", io::json::dump(config_json(tr.gan().config(), tr.options())));
  const auto& motions = tr.motions();
  const auto& pyr = tr.pyramid();
  ck.put_i64("motions", static_cast<int64_t>(motions.size()));
  for (size_t k = 0; k < motions.size(); ++k) {
    const std::string p = fmt::format("motion{}.", k);
    const auto& m = motions[k];
    ck.put_text(p + "name", m.name);
    ck.put_text(p + "skeleton", io::json::dump(skeleton_json(m.clip.skeleton)));
    ck.put_text(p + "rig", io::json::dump(rig_json(m.clip.rig)));
    ck.put_tensor(p + "begin", from_vector({m.begin.x(), m.begin.y()}, {2}, DType::F64));
    ck.put_f64(p + "frame_time", m.clip.motion.frame_time);
    ck.put_tensor(p + "features", matrix_tensor(m.features));
    ck.put_tensor(p + "zstar", tr.zstar()[k]);
    std::vector<double> len, amp;
    for (int s = 0; s < pyr.S; ++s) {
      len.push_back(static_cast<double>(pyr.lengths[s][k]));
      amp.push_back(pyr.amplitude[s][k]);
    }
    ck.put_tensor(p + "lengths", from_vector(len, {pyr.S}, DType::I64));
    ck.put_tensor(p + "amplitudes", from_vector(amp, {pyr.S}, DType::F64));
  }
  for (auto& n : tr.gan().named_tensors()) ck.put_tensor("net." + n.name, pack(n.tensor, n.topo));
  // Adam moments of masked weights are 0 outside the mask too (their gradients are masked).
  std::unordered_map<const TensorImpl*, Topology> topo_of;
  for (auto& n : tr.gan().named_tensors())
    if (n.topo) topo_of[n.tensor.impl_ptr().get()] = n.topo;
  // Training state.
  const TrainerState& st = tr.state();
  ck.put_i64("train.group", st.group);
  ck.put_i64("train.iteration", st.iteration);
  ck.put_i64("train.finished", st.finished ? 1 : 0);
  ck.put_tensor("train.rng_offset", tr.rng_offset());
  auto put_adam = [&](const std::string& p, Adam& a) {
    ck.put_tensor(p + ".step", a.step_count());
    const auto& g = a.groups();
    const size_t n = g.empty() ? 0 : g[0].params.size();
    ck.put_i64(p + ".count", static_cast<int64_t>(n));
    for (size_t i = 0; i < n; ++i) {
      auto it = topo_of.find(g[0].params[i].impl_ptr().get());
      Topology t = it == topo_of.end() ? nullptr : it->second;
      ck.put_tensor(fmt::format("{}.m{}", p, i), pack(g[0].m[i], t));
      ck.put_tensor(fmt::format("{}.v{}", p, i), pack(g[0].v[i], t));
    }
  };
  put_adam("train.adam_g", tr.generator_optimizer());
  put_adam("train.adam_d", tr.critic_optimizer());
  auto& pools = tr.fake_pools();
  for (size_t s = 0; s < pools.size(); ++s) {
    ck.put_i64(fmt::format("train.pool{}.size", s), static_cast<int64_t>(pools[s].size()));
    for (size_t j = 0; j < pools[s].size(); ++j) ck.put_tensor(fmt::format("train.pool{}.{}", s, j), pools[s][j]);
  }
  ck.save(path);
}

Options model_options(const std::string& path) {
  io::Checkpoint ck = read_checked(path);
  return stored_options(ck, path);
}

// The order of the checks is docs/checkpoint-format.md "Trust": each step relies only on what the steps
// before it established, so nothing unchecked is ever used as a size or an index.
namespace {
Model model_from(const io::Checkpoint& ck, const std::string& path) {
  Model m;
  m.options = stored_options(ck, path);
  const Settings st(m.options);
  const int64_t K = ck.i64("motions");
  trust::Where{path, "motions"}.check(K >= 1 && K <= trust::kMaxMotions, "{} motions stored, expected 1..{}", K,
                                      trust::kMaxMotions);
  std::vector<int> T;
  for (int64_t k = 0; k < K; ++k) {
    m.motions.push_back(read_motion(ck, k, path));
    T.push_back(m.motions.back().frames());
  }
  // Across motions: names usable in maps, one shared skeleton structure (the network is shared).
  for (int64_t k = 0; k < K; ++k) {
    const trust::Where w{path, fmt::format("motion{}.name", k)};
    const std::string why = clip_name_problem(m.motions[k].name);
    w.check(why.empty(), "{}", why);
    for (int64_t j = 0; j < k; ++j)
      w.check(m.motions[j].name != m.motions[k].name, "motion {} is also named '{}'", j, m.motions[k].name);
  }
  const io::Skeleton& sk0 = m.motions[0].skeleton;
  for (int64_t k = 1; k < K; ++k) {
    const io::Skeleton& sk = m.motions[k].skeleton;
    trust::Where{path, fmt::format("motion{}.skeleton", k)}.check(
        sk.names == sk0.names && sk.parents == sk0.parents && sk.contacts == sk0.contacts,
        "its joints, parents or contacts differ from motion 0's (one network serves all motions)");
  }
  // The pyramid is recomputed from the stored motions and options and must be the stored one.
  const int S = trust::within(trust::Where{path, "options"}, [&] { return io::stage_count(T, st.stages, st.pyramid); });
  const int64_t C = sk0.num_channels();
  m.lengths.assign(S, std::vector<int64_t>(K));
  m.amplitude.assign(S, std::vector<double>(K));
  for (int64_t k = 0; k < K; ++k) {
    const std::string p = fmt::format("motion{}.", k);
    const std::vector<int> want = io::training_levels(T[k], S, st.pyramid);
    const auto len = stored_tensor(ck, p + "lengths", DType::I64, {S}, path).to_std<int64_t>();
    const auto amp = stored_tensor(ck, p + "amplitudes", DType::F64, {S}, path).to_vector();
    for (int s = 0; s < S; ++s) {
      trust::Where{path, p + "lengths"}.check(len[s] == want[s], "level {} is {}; the stored {} frames give {}", s + 1,
                                              len[s], T[k], want[s]);
      trust::Where{path, p + "amplitudes"}.check(amp[s] >= 0 && amp[s] <= 1e6, "a_{} = {} is outside [0, 1e6]", s + 1,
                                                 amp[s]);
      m.lengths[s][k] = len[s];
      m.amplitude[s][k] = amp[s];
    }
    m.zstar.push_back(stored_tensor(ck, p + "zstar", DType::F32, {C, len[0]}, path));
  }
  // The network configuration is what training derives from the skeleton and options (format 2 stores
  // nothing else; format 1 also stored it, and that copy must be the derived one).
  const GanConfig cfg = trust::within(trust::Where{path, "options"}, [&] { return network_config(sk0, st, K, S); });
  if (ck.i64("model.version") == 1)
    trust::check_stored_network(trust::read_network(stored_json(ck, "network", path), {path, "network"}), cfg, sk0,
                                m.options, K, {path, "network"});
  trust::check_network_size(cfg, stored_network_elements(ck), {path, "net.*"});
  // Inference only: no random initialisation for the file to overwrite, and no critics (load_weights).
  m.gan = Gan::for_inference(cfg);
  load_weights(ck, m.gan, path);
  m.iterations_per_group = st.iterations;
  trust::check_progress(ck.i64("train.group"), ck.i64("train.iteration"), ck.i64("train.finished"), group_count(st, S),
                        m.iterations_per_group, path);
  m.state.group = static_cast<int>(ck.i64("train.group"));
  m.state.iteration = ck.i64("train.iteration");
  m.state.finished = ck.i64("train.finished") != 0;
  m.id = fmt::format("{:016x}", ck.file_checksum());
  return m;
}
}  // namespace

Model load_model(const std::string& path) { return model_from(read_checked(path), path); }

Model load_model_bytes(const uint8_t* data, size_t size, const std::string& source) {
  return model_from(checked(io::Checkpoint::from_bytes(data, size, source), source), source);
}

void restore_trainer(Trainer& tr, const std::string& path) {
  NoGradGuard ng;
  io::Checkpoint ck = read_checked(path);
  Options stored = stored_options(ck, path);
  SB_CHECK(stored == tr.options(),
           "[train] {}: the options differ from those the model was trained with; resume with the stored ones", path);
  const int64_t K = ck.i64("motions");
  SB_CHECK(K == static_cast<int64_t>(tr.motions().size()), "[train] {}: the model was trained on {} clips, {} given",
           path, K, tr.motions().size());
  for (int64_t k = 0; k < K; ++k) {
    const std::string name = fmt::format("motion{}.features", k);
    const auto& g = tr.motions()[k].features;
    const Shape& fs = ck.tensor_shape(name);
    SB_CHECK(fs == Shape({g.rows(), g.cols()}) && tensor_matrix(ck.tensor(name)) == g,
             "[train] {}: clip {} ('{}') is not the motion the model was trained on", path, k + 1,
             tr.motions()[k].name);
  }
  // The trainer built its own network from the clips and options; the stored weights must fit it.
  load_weights(ck, tr.gan(), path);
  // Progress first: begin_group indexes the group list with it.
  trust::check_progress(ck.i64("train.group"), ck.i64("train.iteration"), ck.i64("train.finished"),
                        static_cast<int64_t>(tr.groups().size()), tr.iterations_per_group(), path);
  tr.state().group = static_cast<int>(ck.i64("train.group"));
  tr.state().iteration = ck.i64("train.iteration");
  tr.state().finished = ck.i64("train.finished") != 0;
  tr.rng_offset().copy_(stored_tensor(ck, "train.rng_offset", DType::I64, {1}, path));
  tr.begin_group();
  std::unordered_map<const TensorImpl*, Topology> topo_of;
  for (auto& n : tr.gan().named_tensors())
    if (n.topo) topo_of[n.tensor.impl_ptr().get()] = n.topo;
  auto get_adam = [&](const std::string& p, Adam& a) {
    Tensor step = stored_tensor(ck, p + ".step", DType::I64, {1}, path);
    trust::Where{path, p + ".step"}.check(step.to_std<int64_t>()[0] >= 0, "a negative step count {}",
                                          step.to_std<int64_t>()[0]);
    a.step_count().copy_(step);
    auto& g = a.groups();
    const int64_t n = ck.i64(p + ".count");
    SB_CHECK(n == (g.empty() ? 0 : static_cast<int64_t>(g[0].params.size())),
             "[train] {}: optimizer state '{}' does not match the network", path, p);
    for (int64_t i = 0; i < n; ++i) {
      auto it = topo_of.find(g[0].params[i].impl_ptr().get());
      Topology t = it == topo_of.end() ? nullptr : it->second;
      for (const char* which : {"m", "v"}) {
        Tensor& dst = which[0] == 'm' ? g[0].m[i] : g[0].v[i];
        const std::string name = fmt::format("{}.{}{}", p, which, i);
        const Shape want = t ? Shape{t->masked_weights()} : dst.shape();
        Tensor v = stored_tensor(ck, name, dst.dtype(), want, path);
        if (which[0] == 'v')
          for (double x : v.to_vector()) trust::Where{path, name}.check(x >= 0, "holds a negative second moment {}", x);
        dst.copy_(unpack(v, dst.shape(), t));
      }
    }
  };
  get_adam("train.adam_g", tr.generator_optimizer());
  get_adam("train.adam_d", tr.critic_optimizer());
  // Pool p holds fakes of batch p / S at stage p % S: C x (its motions' frames at that stage), flat.
  auto& pools = tr.fake_pools();
  const auto& pyr = tr.pyramid();
  const bool per_motion = tr.settings().batching == Batching::sequential_steps;
  for (size_t s = 0; s < pools.size(); ++s) {
    pools[s].clear();
    const std::string size_name = fmt::format("train.pool{}.size", s);
    const int64_t n = ck.has(size_name) ? ck.i64(size_name) : 0;
    const int64_t cap = tr.settings().pool_size;
    trust::Where{path, size_name}.check(n >= 0 && n <= cap, "{} is outside 0..{} (pool_size)", n, cap);
    const int stage = static_cast<int>(s % static_cast<size_t>(pyr.S));
    const int batch = static_cast<int>(s / static_cast<size_t>(pyr.S));
    int64_t frames = 0;
    for (int k = 0; k < pyr.K; ++k)
      if (!per_motion || k == batch) frames += pyr.lengths[stage][k];
    for (int64_t j = 0; j < n; ++j)
      pools[s].push_back(
          stored_tensor(ck, fmt::format("train.pool{}.{}", s, j), DType::F32, {pyr.C * frames}, path).to(tr.device()));
  }
}

}  // namespace sb::model
