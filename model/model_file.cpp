// Model file writer and readers (model/model_file.h) on top of the io/checkpoint container.
#include "model/model_file.h"

#include <unordered_map>

#include "io/checkpoint.h"
#include "model/json.h"
#include "model/topology.h"

namespace sb::model {

namespace {

using json::Value;

Value vec3(const Eigen::Vector3d& v) { return Value::array({v.x(), v.y(), v.z()}); }
Eigen::Vector3d to_vec3(const Value& v) { return {v[0].as_number(), v[1].as_number(), v[2].as_number()}; }
Value mat3(const Eigen::Matrix3d& m) {
  Value a = Value::array();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) a.push(m(i, j));
  return a;
}
Eigen::Matrix3d to_mat3(const Value& v) {
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = v[i * 3 + j].as_number();
  return m;
}
template <class T>
Value ints(const std::vector<T>& xs) {
  Value a = Value::array();
  for (auto x : xs) a.push(static_cast<int64_t>(x));
  return a;
}
std::vector<int> to_ints(const Value& v) {
  std::vector<int> out;
  for (auto& x : v.as_array()) out.push_back(static_cast<int>(x.as_int()));
  return out;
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

io::Skeleton skeleton_from(const Value& o) {
  io::Skeleton sk;
  sk.family = o.at("family").as_string();
  for (auto& n : o.at("names").as_array()) sk.names.push_back(n.as_string());
  sk.parents = to_ints(o.at("parents"));
  for (auto& v : o.at("offsets").as_array()) sk.offsets.push_back(to_vec3(v));
  for (auto& e : o.at("orders").as_array()) sk.orders.push_back(io::EulerOrder::parse(e.as_string()));
  sk.source_index = to_ints(o.at("source_index"));
  sk.contacts = to_ints(o.at("contacts"));
  sk.contact_threshold = o.at("contact_threshold").as_number();
  SB_CHECK(sk.parents.size() == sk.names.size() && sk.offsets.size() == sk.names.size() &&
               sk.orders.size() == sk.names.size(),
           "[model] the stored skeleton is inconsistent ({} names, {} parents)", sk.names.size(), sk.parents.size());
  return sk;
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

io::SourceRig rig_from(const Value& o) {
  io::SourceRig r;
  for (auto& jo : o.at("joints").as_array()) {
    io::BvhJoint j;
    j.raw_name = jo.at("raw_name").as_string();
    j.name = jo.at("name").as_string();
    j.parent = static_cast<int>(jo.at("parent").as_int());
    j.offset = to_vec3(jo.at("offset"));
    for (auto& c : jo.at("channels").as_array()) {
      const int64_t v = c.as_int();
      SB_CHECK(v >= 0 && v < 6, "[model] stored channel type {} is invalid", v);
      j.channels.push_back(static_cast<io::ChannelType>(v));
    }
    for (auto& e : jo.at("end_sites").as_array()) j.end_sites.push_back(to_vec3(e));
    j.first_channel = static_cast<int>(jo.at("first_channel").as_int());
    r.bvh.joints.push_back(std::move(j));
  }
  r.bvh.num_channels = static_cast<int>(o.at("num_channels").as_int());
  r.unit_scale = o.at("unit_scale").as_number();
  r.collapsed = to_ints(o.at("collapsed"));
  r.motion_root = static_cast<int>(o.at("motion_root").as_int());
  r.up = to_mat3(o.at("up"));
  for (auto& m : o.at("rest_first").as_array()) r.rest_first.push_back(to_mat3(m));
  for (auto& m : o.at("rest_mean").as_array()) r.rest_mean.push_back(to_mat3(m));
  for (auto& v : o.at("rest_translation").as_array()) r.rest_translation.push_back(to_vec3(v));
  return r;
}

Value config_json(const GanConfig& c) {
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
  o.set("cond_type", c.cond_type);
  o.set("cond_norm", c.cond_norm);
  o.set("cond_position", c.cond_position);
  return o;
}

GanConfig config_from(const Value& o) {
  GanConfig c;
  c.entities = o.at("entities").as_int();
  c.channels = o.at("channels").as_int();
  c.map_channels = o.at("map_channels").as_int();
  c.stages = static_cast<int>(o.at("stages").as_int());
  for (auto& row : o.at("neighbours").as_array()) c.neighbours.push_back(to_ints(row));
  for (auto& b : o.at("conditioned").as_array()) c.conditioned.push_back(b.as_bool());
  c.cond_type = o.at("cond_type").as_string();
  c.cond_norm = o.at("cond_norm").as_string();
  c.cond_position = o.at("cond_position").as_string();
  SB_CHECK(c.entities > 0 && c.channels == 6 * c.entities && c.stages >= 1 && c.stages <= 64 &&
               static_cast<int64_t>(c.neighbours.size()) == c.entities &&
               static_cast<int>(c.conditioned.size()) == c.stages,
           "[model] the stored network configuration is inconsistent");
  return c;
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
Tensor mask_index(const Topology& topo) {
  std::vector<int64_t> idx;
  auto m = topo->mask(DType::F64).to_vector();
  for (size_t i = 0; i < m.size(); ++i)
    if (m[i] != 0.0) idx.push_back(static_cast<int64_t>(i));
  return from_indices(idx);
}
Tensor pack(const Tensor& w, const Topology& topo) {
  if (!topo) return w;
  return ops::index_select(ops::reshape(w.detach().contiguous(), {-1}), 0, mask_index(topo));
}
Tensor unpack(const Tensor& packed, const Tensor& like, const Topology& topo) {
  if (!topo) return packed;
  return ops::reshape(ops::index_add(packed, 0, mask_index(topo), like.numel()), like.shape());
}

void check_finite(const Tensor& t, const std::string& name, const std::string& path) {
  if (t.dtype() == DType::I64) return;
  for (double v : t.to_vector()) SB_CHECK(std::isfinite(v), "[model] {}: entry '{}' holds NaN/Inf; the file is damaged", path, name);
}

// The file's contents common to inference and resume.
io::Checkpoint checked(io::Checkpoint ck, const std::string& path) {
  ck.require_kind("model");
  const int64_t v = ck.i64("model.version");
  SB_CHECK(v >= 1 && v <= kModelVersion, "[model] {}: model version {} is newer than this skelblend reads ({})", path, v,
           kModelVersion);
  return ck;
}

io::Checkpoint read_checked(const std::string& path) { return checked(io::Checkpoint::load(path), path); }

// Copies stored network tensors into a freshly built Gan, checking names and shapes.
void load_weights(const io::Checkpoint& ck, Gan& gan, const std::string& path) {
  for (auto& n : gan.named_tensors()) {
    const std::string key = "net." + n.name;
    Tensor v = ck.tensor(key);
    const Shape want = n.topo ? Shape{n.topo->masked_weights()} : n.tensor.shape();
    SB_CHECK(v.shape() == want && v.dtype() == n.tensor.dtype(), "[model] {}: entry '{}' is {}, expected {} {}", path,
             key, v.describe(), dtype_name(n.tensor.dtype()), shape_str(want));
    check_finite(v, key, path);
    n.tensor.copy_(unpack(v, n.tensor, n.topo));
  }
}

}  // namespace

std::vector<std::string> Model::names() const {
  std::vector<std::string> n;
  for (auto& m : motions) n.push_back(m.name);
  return n;
}

void save_model(const std::string& path, Trainer& tr) {
  NoGradGuard ng;
  io::Checkpoint ck("model");
  ck.put_i64("model.version", kModelVersion);
  ck.put_text("options", tr.options().to_json());
  ck.put_text("network", json::dump(config_json(tr.gan().config())));
  const auto& motions = tr.motions();
  const auto& pyr = tr.pyramid();
  ck.put_i64("motions", static_cast<int64_t>(motions.size()));
  for (size_t k = 0; k < motions.size(); ++k) {
    const std::string p = fmt::format("motion{}.", k);
    const auto& m = motions[k];
    ck.put_text(p + "name", m.name);
    ck.put_text(p + "skeleton", json::dump(skeleton_json(m.clip.skeleton)));
    ck.put_text(p + "rig", json::dump(rig_json(m.clip.rig)));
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
  return Options::from_json(ck.text("options"), true);
}

namespace {
Model model_from(const io::Checkpoint& ck, const std::string& path) {
  Model m;
  m.options = Options::from_json(ck.text("options"), true);
  GanConfig cfg = config_from(json::parse(ck.text("network")));
  const int64_t K = ck.i64("motions");
  SB_CHECK(K >= 1 && K <= 1024, "[model] {}: {} motions stored; the file is damaged", path, K);
  m.lengths.assign(cfg.stages, std::vector<int64_t>(K));
  m.amplitude.assign(cfg.stages, std::vector<double>(K));
  for (int64_t k = 0; k < K; ++k) {
    const std::string p = fmt::format("motion{}.", k);
    TrainedMotion t;
    t.name = ck.text(p + "name");
    t.skeleton = skeleton_from(json::parse(ck.text(p + "skeleton")));
    t.rig = rig_from(json::parse(ck.text(p + "rig")));
    auto b = ck.tensor(p + "begin").to_vector();
    SB_CHECK(b.size() == 2, "[model] {}: '{}begin' must hold 2 values", path, p);
    t.begin = {b[0], b[1]};
    t.frame_time = ck.f64(p + "frame_time");
    t.features = tensor_matrix(ck.tensor(p + "features"));
    SB_CHECK(t.features.rows() == cfg.channels, "[model] {}: motion {} has {} feature channels, the network {}", path,
             k, t.features.rows(), cfg.channels);
    Tensor z = ck.tensor(p + "zstar");
    check_finite(z, p + "zstar", path);
    m.zstar.push_back(z);
    auto len = ck.tensor(p + "lengths").to_std<int64_t>();
    auto amp = ck.tensor(p + "amplitudes").to_vector();
    SB_CHECK(static_cast<int>(len.size()) == cfg.stages && static_cast<int>(amp.size()) == cfg.stages,
             "[model] {}: motion {} stores {} levels, the network has {} stages", path, k, len.size(), cfg.stages);
    for (int s = 0; s < cfg.stages; ++s) {
      SB_CHECK(len[s] >= 3 && len[s] <= 10000000, "[model] {}: motion {} stage {} length {} is invalid", path, k, s + 1,
               len[s]);
      m.lengths[s][k] = len[s];
      m.amplitude[s][k] = amp[s];
    }
    SB_CHECK(z.shape() == Shape({cfg.channels, len[0]}), "[model] {}: z* of motion {} is {}, expected ({}, {})", path, k,
             z.describe(), cfg.channels, len[0]);
    m.motions.push_back(std::move(t));
  }
  m.gan = Gan(cfg, static_cast<uint64_t>(m.options.i64("seed")));
  load_weights(ck, m.gan, path);
  m.state.group = static_cast<int>(ck.i64("train.group"));
  m.state.iteration = ck.i64("train.iteration");
  m.state.finished = ck.i64("train.finished") != 0;
  m.iterations_per_group = m.options.i64("iterations");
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
  Options stored = Options::from_json(ck.text("options"), true);
  SB_CHECK(stored == tr.options(), "[train] {}: the options differ from those the model was trained with; resume with the stored ones", path);
  const int64_t K = ck.i64("motions");
  SB_CHECK(K == static_cast<int64_t>(tr.motions().size()), "[train] {}: the model was trained on {} clips, {} given",
           path, K, tr.motions().size());
  for (int64_t k = 0; k < K; ++k) {
    Eigen::MatrixXd f = tensor_matrix(ck.tensor(fmt::format("motion{}.features", k)));
    const auto& g = tr.motions()[k].features;
    SB_CHECK(f.rows() == g.rows() && f.cols() == g.cols() && f == g,
             "[train] {}: clip {} ('{}') is not the motion the model was trained on", path, k + 1, tr.motions()[k].name);
  }
  load_weights(ck, tr.gan(), path);
  tr.state().group = static_cast<int>(ck.i64("train.group"));
  tr.state().iteration = ck.i64("train.iteration");
  tr.state().finished = ck.i64("train.finished") != 0;
  tr.rng_offset().copy_(ck.tensor("train.rng_offset"));
  tr.begin_group();
  std::unordered_map<const TensorImpl*, Topology> topo_of;
  for (auto& n : tr.gan().named_tensors())
    if (n.topo) topo_of[n.tensor.impl_ptr().get()] = n.topo;
  auto get_adam = [&](const std::string& p, Adam& a) {
    a.step_count().copy_(ck.tensor(p + ".step"));
    auto& g = a.groups();
    const int64_t n = ck.i64(p + ".count");
    SB_CHECK(n == (g.empty() ? 0 : static_cast<int64_t>(g[0].params.size())), "[train] {}: optimizer state '{}' does not match the network", path, p);
    for (int64_t i = 0; i < n; ++i) {
      auto it = topo_of.find(g[0].params[i].impl_ptr().get());
      Topology t = it == topo_of.end() ? nullptr : it->second;
      for (const char* which : {"m", "v"}) {
        Tensor& dst = which[0] == 'm' ? g[0].m[i] : g[0].v[i];
        Tensor v = ck.tensor(fmt::format("{}.{}{}", p, which, i));
        SB_CHECK(v.numel() == (t ? t->masked_weights() : dst.numel()), "[train] {}: optimizer entry {}.{}{} has the wrong size",
                 path, p, which, i);
        dst.copy_(unpack(v, dst, t));
      }
    }
  };
  get_adam("train.adam_g", tr.generator_optimizer());
  get_adam("train.adam_d", tr.critic_optimizer());
  auto& pools = tr.fake_pools();
  for (size_t s = 0; s < pools.size(); ++s) {
    pools[s].clear();
    const int64_t n = ck.has(fmt::format("train.pool{}.size", s)) ? ck.i64(fmt::format("train.pool{}.size", s)) : 0;
    for (int64_t j = 0; j < n; ++j) pools[s].push_back(ck.tensor(fmt::format("train.pool{}.{}", s, j)).to(tr.device()));
  }
}

}  // namespace sb::model
