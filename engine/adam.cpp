// Adam (engine/adam.h): moments allocated once per parameter, the step counter a tensor.
#include "engine/adam.h"

#include <algorithm>
#include <cstring>
#include <type_traits>
#include <utility>

#include "engine/conv_topology.h"
#include "engine/op_support.h"
#include "kernels/cuda/graph.h"
#include "kernels/cuda_backend.h"

namespace sb {

Adam::Adam(std::vector<Tensor> params, AdamOptions options) { add_param_group(std::move(params), options); }

void Adam::add_param_group(std::vector<Tensor> params, AdamOptions options) {
  Group g;
  g.options = options;
  if (!params.empty() && params[0].defined() && params[0].device() != step_.device())
    step_ = step_.to(params[0].device());
  for (auto& p : params) {
    SB_CHECK(p.defined() && p.is_leaf() && p.requires_grad() && p.is_contiguous(),
             "[adam] expected contiguous leaf parameters that require gradients, got {}", p.describe());
    g.m.push_back(zeros(p.shape(), p.dtype(), p.device()));
    g.v.push_back(zeros(p.shape(), p.dtype(), p.device()));
    g.runs.emplace_back();
    g.addends.emplace_back();
  }
  g.params = std::move(params);
  groups_.push_back(std::move(g));
}

namespace detail {

// A group's multi-tensor table for element type T: the host slots and chunk starts of kernels/adam.h's
// AdamTable, their device copy on CUDA ([slots | chunk_start], one upload), and the key of the tensors
// they describe (parameter, moment and run pointers with the sizes), compared at every step.
template <class T>
struct MultiTable {
  Device device = Device::CPU;
  std::vector<int64_t> key;
  std::vector<kern::AdamSlot<T>> slots;
  std::vector<int64_t> chunk_start;
  std::shared_ptr<void> device_copy;
  bool distinct = true;  // no tensor appears twice (one launch must not update an element twice)
  kern::AdamTable<T> view() const {
    kern::AdamTable<T> t;
    t.count = static_cast<int64_t>(slots.size());
    t.slots = slots.data();
    t.chunk_start = chunk_start.data();
    if (device_copy) {
      t.d_slots = static_cast<const kern::AdamSlot<T>*>(device_copy.get());
      t.d_chunk_start = reinterpret_cast<const int64_t*>(t.d_slots + slots.size());
    }
    return t;
  }
};

}  // namespace detail

struct AdamTables {
  detail::MultiTable<float> f32;
  detail::MultiTable<double> f64;
  template <class T>
  detail::MultiTable<T>& get() {
    if constexpr (std::is_same<T, float>::value)
      return f32;
    else
      return f64;
  }
};

namespace {

std::vector<int64_t> table_key(const Adam::Group& grp, Device device) {
  std::vector<int64_t> k;
  k.reserve(grp.params.size() * 6 + 1);
  k.push_back(static_cast<int64_t>(device));
  for (size_t i = 0; i < grp.params.size(); ++i) {
    const std::vector<int64_t>& r = grp.runs[i];
    const bool runs = device == Device::CPU && !r.empty();
    for (const Tensor* t : {&grp.params[i], &grp.m[i], &grp.v[i]})
      k.push_back(static_cast<int64_t>(reinterpret_cast<intptr_t>(t->raw_data())));
    k.push_back(grp.params[i].numel());
    k.push_back(runs ? static_cast<int64_t>(reinterpret_cast<intptr_t>(r.data())) : 0);
    k.push_back(runs ? static_cast<int64_t>(r.size()) : 0);
  }
  return k;
}

}  // namespace

void Adam::step() {
  if (step_.device() == Device::CUDA)
    kern::gpu::increment_step(step_.data<int64_t>());
  else
    *step_.data<int64_t>() += 1;
  for (auto& grp : groups_) {
    if (per_tensor_ || !step_multi(grp)) step_per_tensor(grp);
    for (Tensor& a : grp.addends) a = Tensor();
  }
}

void Adam::add_gradient_term(const Tensor& param, const Tensor& addend) {
  for (auto& grp : groups_)
    for (size_t i = 0; i < grp.params.size(); ++i)
      if (grp.params[i].raw_data() == param.raw_data() && grp.params[i].numel() == param.numel()) {
        SB_CHECK(addend.defined() && addend.shape() == param.shape() && addend.dtype() == param.dtype() &&
                     addend.device() == param.device(),
                 "[adam] a gradient term {} does not match parameter {}",
                 addend.defined() ? addend.describe() : std::string("(undefined)"), param.describe());
        SB_CHECK(!grp.addends[i].defined(), "[adam] parameter {} already has a second gradient term", param.describe());
        grp.addends[i] = addend.detach();
        return;
      }
  SB_FAIL("[adam] add_gradient_term: {} is not a parameter of this optimizer", param.describe());
}

namespace {
// Parameter i's gradient terms for a step: its gradient and, if any, the second term (which is the
// gradient where none was accumulated).
std::pair<Tensor, Tensor> gradient_terms(const Adam::Group& grp, size_t i) {
  Tensor g = grp.params[i].grad(), a = grp.addends[i];
  if (!g.defined()) return {a, Tensor()};
  return {g, a};
}
}  // namespace

void Adam::step_per_tensor(Group& grp) {
  for (size_t i = 0; i < grp.params.size(); ++i) {
    Tensor& p = grp.params[i];
    auto [g, a] = gradient_terms(grp, i);
    if (!g.defined()) continue;
    if (a.defined()) g = ops::add(g.detach(), a);
    SB_CHECK(p.device() == step_.device(), "[adam] parameter {} is not on the optimizer's device ({})", p.describe(),
             device_name(step_.device()));
    Tensor gc = g.contiguous();
    SB_CHECK(gc.shape() == p.shape() && gc.dtype() == p.dtype(), "[adam] gradient {} does not match parameter {}",
             gc.describe(), p.describe());
    detail::dispatch_float("adam", p.dtype(), [&](auto t) {
      using T = decltype(t);
      const std::vector<int64_t>& runs = grp.runs[i];
      if (!runs.empty() && p.device() == Device::CPU)
        kern::adam_update_runs<T>(static_cast<int64_t>(runs.size() / 2), runs.data(), p.data<T>(), gc.data<T>(),
                                  grp.m[i].data<T>(), grp.v[i].data<T>(), step_.data<int64_t>(), grp.options);
      else
        SB_KERNEL(p.device(), adam_update<T>)
      (p.numel(), p.data<T>(), gc.data<T>(), grp.m[i].data<T>(), grp.v[i].data<T>(), step_.data<int64_t>(),
       grp.options);
    });
  }
}

// One multi-tensor update of the group; false (nothing done) where it does not apply: mixed element
// types, a tensor listed twice, or a table that would need an upload inside a CUDA-graph capture.
bool Adam::step_multi(Group& grp) {
  if (grp.params.empty()) return true;
  const DType dt = grp.params[0].dtype();
  for (const Tensor& p : grp.params)
    if (p.dtype() != dt) return false;
  const Device dev = step_.device();
  // The gradients, checked as the per-tensor update checks them; kept alive until the launch.
  std::vector<Tensor> grads(grp.params.size()), seconds(grp.params.size());
  bool any = false, any_second = false;
  for (size_t i = 0; i < grp.params.size(); ++i) {
    const Tensor& p = grp.params[i];
    auto [g, a] = gradient_terms(grp, i);
    if (!g.defined()) continue;
    SB_CHECK(p.device() == dev, "[adam] parameter {} is not on the optimizer's device ({})", p.describe(),
             device_name(dev));
    grads[i] = g.contiguous();
    SB_CHECK(grads[i].shape() == p.shape() && grads[i].dtype() == p.dtype(),
             "[adam] gradient {} does not match parameter {}", grads[i].describe(), p.describe());
    any = true;
    if (a.defined()) {
      seconds[i] = a.contiguous();
      any_second = true;
    }
  }
  if (!any) return true;
  bool done = false;
  detail::dispatch_float("adam", dt, [&](auto tag) {
    using T = decltype(tag);
    if (!grp.table) grp.table = std::make_shared<AdamTables>();
    detail::MultiTable<T>* t = &grp.table->template get<T>();
    std::vector<int64_t> key = table_key(grp, dev);
    if (t->key != key) {
      // A rebuild uploads the table: not inside a capture (the per-tensor kernels serve that step).
      if (dev == Device::CUDA && cuda::graph_capturing()) return;
      *t = detail::MultiTable<T>();
      t->device = dev;
      t->key = std::move(key);
      std::vector<const void*> seen;
      for (size_t i = 0; i < grp.params.size(); ++i) {
        kern::AdamSlot<T> s;
        s.p = grp.params[i].data<T>();
        s.m = grp.m[i].data<T>();
        s.v = grp.v[i].data<T>();
        s.n = grp.params[i].numel();
        const std::vector<int64_t>& r = grp.runs[i];
        if (dev == Device::CPU && !r.empty()) {
          s.nruns = static_cast<int64_t>(r.size() / 2);
          s.runs = r.data();
        }
        t->slots.push_back(s);
        seen.push_back(s.p);
      }
      std::sort(seen.begin(), seen.end());
      t->distinct = std::adjacent_find(seen.begin(), seen.end()) == seen.end();
      t->chunk_start.resize(t->slots.size() + 1);
      kern::adam_chunk_starts<T>(static_cast<int64_t>(t->slots.size()), t->slots.data(), t->chunk_start.data());
      if (dev == Device::CUDA) {
        const size_t sb = t->slots.size() * sizeof(kern::AdamSlot<T>);
        std::vector<unsigned char> host(sb + t->chunk_start.size() * sizeof(int64_t));
        std::memcpy(host.data(), t->slots.data(), sb);
        std::memcpy(host.data() + sb, t->chunk_start.data(), t->chunk_start.size() * sizeof(int64_t));
        t->device_copy = cuda::upload(host.data(), host.size());
      }
    }
    if (!t->distinct) return;
    std::vector<const T*> gp(grp.params.size(), nullptr), gp2(grp.params.size(), nullptr);
    for (size_t i = 0; i < grads.size(); ++i) {
      if (grads[i].defined()) gp[i] = grads[i].template data<T>();
      if (seconds[i].defined()) gp2[i] = seconds[i].template data<T>();
    }
    SB_KERNEL(dev, adam_update_multi<T>)
    (t->view(), gp.data(), any_second ? gp2.data() : nullptr, step_.data<int64_t>(), grp.options);
    done = true;
  });
  return done;
}

void Adam::set_mask(const Tensor& param, const ConvTopology& topo) {
  SB_CHECK(param.defined() && param.dim() == 3 && param.shape()[0] == topo.cout() && param.shape()[1] == topo.cin() &&
               param.shape()[2] == topo.ksize,
           "[adam] set_mask expected a ({}, {}, {}) conv weight, got {}", topo.cout(), topo.cin(), topo.ksize,
           param.defined() ? param.describe() : std::string("an undefined tensor"));
  // Row o reads input entities nbr_idx[nbr_ptr[e] ..] (e = o / cout_per), each a contiguous block of
  // cin_per * ksize weights; neighbouring entities merge into one run.
  std::vector<int64_t> runs;
  const int64_t blk = topo.cin_per * topo.ksize, row = topo.cin() * topo.ksize;
  for (int64_t o = 0; o < topo.cout(); ++o) {
    const int64_t e = o / topo.cout_per;
    for (int32_t q = topo.nbr_ptr[e]; q < topo.nbr_ptr[e + 1]; ++q) {
      const int64_t b = o * row + topo.nbr_idx[q] * blk;
      if (!runs.empty() && runs.back() == b)
        runs.back() = b + blk;
      else
        runs.insert(runs.end(), {b, b + blk});
    }
  }
  for (auto& grp : groups_)
    for (size_t i = 0; i < grp.params.size(); ++i)
      if (grp.params[i].raw_data() == param.raw_data() && grp.params[i].numel() == param.numel()) grp.runs[i] = runs;
}

void Adam::zero_grad() {
  for (auto& grp : groups_) {
    for (auto& p : grp.params) p.zero_grad();
    for (Tensor& a : grp.addends) a = Tensor();
  }
}

}  // namespace sb
