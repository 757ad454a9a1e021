// Adam (engine/adam.h): moments allocated once per parameter, the step counter a tensor.
#include "engine/adam.h"

#include "engine/conv_topology.h"
#include "engine/op_support.h"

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
  }
  g.params = std::move(params);
  groups_.push_back(std::move(g));
}

void Adam::step() {
  if (step_.device() == Device::CUDA)
    kern::gpu::increment_step(step_.data<int64_t>());
  else
    *step_.data<int64_t>() += 1;
  for (auto& grp : groups_) {
    for (size_t i = 0; i < grp.params.size(); ++i) {
      Tensor& p = grp.params[i];
      Tensor g = p.grad();
      if (!g.defined()) continue;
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
  for (auto& grp : groups_)
    for (auto& p : grp.params) p.zero_grad();
}

}  // namespace sb
