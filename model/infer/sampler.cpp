// Inference through the pyramid and decoding for export (model/infer/sampler.h).
#include "model/infer/sampler.h"

#include <exception>
#include <mutex>

#include "io/pyramid.h"
#include "kernels/cuda_backend.h"
#include "model/config/settings.h"
#include "model/train/training_set.h"

namespace sb::model {

using namespace sb::ops;

namespace {
constexpr uint64_t kStreamInferNoise = 101;

// Requests on CUDA take turns. Each host thread queues its kernels on its own stream (the build's
// per-thread default stream), and the engine's device pool hands a block that one request frees to the
// next allocation at once: that reuse is ordered within one stream only, so a request on another thread
// could write a block before a kernel of this one has read it. Holding the turn from before the first
// device allocation until the output is on the host (a blocking copy, which drains this thread's stream)
// and until every device tensor of the request is freed means each block it frees is idle before anyone
// else can get it. A request that throws midway has not drained its stream: the turn waits for the GPU
// before it is given up. Moving a model to the GPU (to_device) takes a turn as well; CPU requests do not.
class GpuTurn {
 public:
  explicit GpuTurn(Device d) : lock_(mutex(), std::defer_lock), exceptions_(std::uncaught_exceptions()) {
    if (d == Device::CUDA) lock_.lock();
  }
  ~GpuTurn() {
    if (!lock_.owns_lock() || std::uncaught_exceptions() <= exceptions_) return;  // a normal return
    try {
      cuda::synchronize();
    } catch (...) {  // the request's own error is the one to report
    }
  }
  GpuTurn(const GpuTurn&) = delete;
  GpuTurn& operator=(const GpuTurn&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex mu;
    return mu;
  }
  std::unique_lock<std::mutex> lock_;
  int exceptions_;  // in flight when the turn began: more at its end means this request threw
};

// A host tensor on `d` (the same tensor on the CPU).
Tensor on(const Tensor& t, Device d) { return t.device() == d ? t : t.to(d); }

// Rows of a (rows, T) tensor resampled to L frames.
Tensor resample_rows(const Tensor& x, int64_t L) {
  const int64_t T = x.size(1);
  return reshape(resample_linear(x, make_segments({T}), make_segments({L})), {x.size(0), L});
}

Tensor noise(const Settings& o, int64_t C, int64_t L, uint64_t seed, const Tensor& offset) {
  if (o.noise == TrainingNoise::broadcast) {
    Tensor row = random_normal({1, L}, seed, kStreamInferNoise, offset);
    advance_offset(offset, L);
    return expand(row, {C, L}).contiguous();
  }
  Tensor n = random_normal({C, L}, seed, kStreamInferNoise, offset);
  advance_offset(offset, C * L);
  return n;
}

// Runs the recursion at one segment of `levels` lengths. z_first: stage-1 noise; later stages get
// `later(s)` (undefined for none).
template <class Later>
Tensor run_chain(Model& m, const std::vector<int64_t>& levels, const std::vector<Tensor>& maps, const Tensor& z_first,
                 Later&& later) {
  const int64_t C = m.gan.config().channels;
  Tensor x = zeros({C, levels[0]}, DType::F32, m.gan.device());
  Tensor out;
  for (int s = 0; s < m.S(); ++s) {
    Segs sg = make_segments({levels[s]});
    Tensor z = s == 0 ? z_first : later(s);
    out = m.gan.stage_forward(s, x, z, maps[s], sg, /*training=*/false);
    if (s + 1 < m.S()) x = reshape(resample_linear(out, sg, make_segments({levels[s + 1]})), {C, levels[s + 1]});
  }
  return out;
}

Eigen::MatrixXd to_matrix(const Tensor& t) { return tensor_features(t); }

}  // namespace

void to_device(Model& m, Device device) {
  // The upload allocates from the device pool too: it takes a turn like a request (GpuTurn).
  const GpuTurn turn(device);
  m.gan.to(device);
  for (Tensor& z : m.zstar) z = on(z, device);
  if (device != Device::CUDA) return;
  for (const Gan::Slot& sl : m.gan.slots())
    if (sl.topo && !sl.critic) (void)sl.topo->geom(Device::CUDA);
  cuda::synchronize();
}

MapContext map_context(const Model& m) {
  MapContext c;
  c.motions = m.K();
  c.names = m.names();
  return c;
}

SampleResult sample(Model& m, const IdMap& map, uint64_t seed) {
  NoGradGuard ng;
  SB_CHECK(map.motions == m.K(), "[sample] the map is for {} motions, the model has {}", map.motions, m.K());
  const Device dev = m.gan.device();
  const GpuTurn turn(dev);      // first: given up after every device tensor below is gone
  const Settings o(m.options);  // parsed once per call: the API may change §9 options after loading
  const int S = m.S();
  const int64_t C = m.gan.config().channels, E = m.gan.config().entities, K = m.K();
  SampleResult r;
  std::vector<int> lv = io::inference_levels(static_cast<int>(map.frames), S, o.pyramid);
  r.levels.assign(lv.begin(), lv.end());
  r.dominant = map.dominant(0);
  // The id map at every stage (direct from full rate, or cascaded down from the finest level).
  std::vector<Tensor> maps(S);
  bool any = false;
  for (int s = 0; s < S; ++s) any = any || m.gan.config().conditioned[s];
  if (any) {
    EncodedMap em = encode_map(map, o.id_encoding_for(K), E, C);
    Tensor full = on(from_vector(std::vector<double>(em.data.begin(), em.data.end()), {em.channels, em.frames}), dev);
    if (o.idmap_resample == IdMapResample::cascade) {
      maps[S - 1] = resample_rows(full, r.levels[S - 1]);
      for (int s = S - 2; s >= 0; --s) maps[s] = resample_rows(maps[s + 1], r.levels[s]);
    } else {
      for (int s = 0; s < S; ++s) maps[s] = resample_rows(full, r.levels[s]);
    }
  }
  // Noise amplitude a_s(t) = sum_k w_k(t) a_{k,s}, the weights resampled to L_s.
  std::vector<double> wt(static_cast<size_t>(K * map.frames));
  for (int64_t t = 0; t < map.frames; ++t)
    for (int64_t k = 0; k < K; ++k) wt[k * map.frames + t] = map.weight(t, k);
  Tensor W = on(from_vector(wt, {K, map.frames}), dev);
  auto amplitude = [&](int s) {
    Tensor Ws = resample_rows(W, r.levels[s]);  // (K, L_s)
    std::vector<double> a;
    for (int64_t k = 0; k < K; ++k) a.push_back(m.amplitude[s][k]);
    Tensor ak = on(from_vector(a, {K, 1}), dev);
    return expand(sum(mul(Ws, ak), {0}, true), {C, r.levels[s]});  // (C, L_s)
  };
  Tensor offset = zeros({1}, DType::I64, dev);
  const bool all_stages = o.infer_noise == InferNoise::all_stages;
  Tensor z1 = mul(noise(o, C, r.levels[0], seed, offset), amplitude(0));
  Tensor out = run_chain(m, r.levels, maps, z1, [&](int s) {
    return all_stages ? mul(noise(o, C, r.levels[s], seed, offset), amplitude(s)) : Tensor();
  });
  r.features = physical_features(to_matrix(out), o.root_velocity_scale);
  return r;
}

SampleResult reconstruct(Model& m, int k) {
  NoGradGuard ng;
  SB_CHECK(k >= 0 && k < m.K(), "[reconstruct] motion {} is not in the model (it has {}: {})", k, m.K(),
           fmt::join(m.names(), ", "));
  const Device dev = m.gan.device();
  const GpuTurn turn(dev);
  const int S = m.S();
  const int64_t C = m.gan.config().channels, E = m.gan.config().entities;
  SampleResult r;
  for (int s = 0; s < S; ++s) r.levels.push_back(m.lengths[s][k]);
  r.dominant = k;
  std::vector<Tensor> maps(S);
  for (int s = 0; s < S; ++s)
    if (m.gan.config().conditioned[s]) {
      EncodedMap em = encode_map(constant_map(k, r.levels[s], m.K()), Settings(m.options).id_encoding_for(m.K()), E, C);
      maps[s] = on(from_vector(std::vector<double>(em.data.begin(), em.data.end()), {em.channels, em.frames}), dev);
    }
  Tensor out = run_chain(m, r.levels, maps, m.zstar[k], [](int) { return Tensor(); });
  r.features = physical_features(to_matrix(out), Settings(m.options).root_velocity_scale);
  return r;
}

DecodedOutput decode_output(const Model& m, const SampleResult& r) {
  DecodedOutput d;
  const Settings o(m.options);
  d.skeleton_motion = o.skeleton_from.value_or(r.dominant);
  SB_CHECK(d.skeleton_motion >= 0 && d.skeleton_motion < m.K(),
           "[export] skeleton_from={} names no trained motion (K = {})", d.skeleton_motion, m.K());
  const TrainedMotion& tm = m.motions[d.skeleton_motion];
  Eigen::Vector2d begin = o.root_start == RootStart::origin ? Eigen::Vector2d::Zero() : m.motions[r.dominant].begin;
  d.decoded = io::decode_features(tm.skeleton, r.features, begin, tm.frame_time, o.rot6d);
  return d;
}

io::BvhData export_output(const Model& m, const DecodedOutput& d, const io::Motion& motion, const std::string& path) {
  const TrainedMotion& tm = m.motions[d.skeleton_motion];
  const Settings o(m.options);
  io::ExportOptions eo;
  eo.rig = o.export_rig;
  eo.dropped_pose = o.dropped_pose;
  eo.units = o.export_units;
  return io::export_bvh(tm.skeleton, tm.rig, motion, eo, path);
}

}  // namespace sb::model
