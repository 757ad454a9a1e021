// Adam (engine/adam.h): moments allocated once per parameter, the step counter a tensor.
#include "engine/adam.h"

#include "engine/op_support.h"

namespace sb {

Adam::Adam(std::vector<Tensor> params, AdamOptions options) { add_param_group(std::move(params), options); }

void Adam::add_param_group(std::vector<Tensor> params, AdamOptions options) {
  Group g;
  g.options = options;
  if (!params.empty() && params[0].defined() && params[0].device() != step_.device()) step_ = step_.to(params[0].device());
  for (auto& p : params) {
    SB_CHECK(p.defined() && p.is_leaf() && p.requires_grad() && p.is_contiguous(),
             "[adam] expected contiguous leaf parameters that require gradients, got {}", p.describe());
    g.m.push_back(zeros(p.shape(), p.dtype(), p.device()));
    g.v.push_back(zeros(p.shape(), p.dtype(), p.device()));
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
        SB_KERNEL(p.device(), adam_update<T>)(p.numel(), p.data<T>(), gc.data<T>(), grp.m[i].data<T>(), grp.v[i].data<T>(),
                             step_.data<int64_t>(), grp.options);
      });
    }
  }
}

void Adam::zero_grad() {
  for (auto& grp : groups_)
    for (auto& p : grp.params) p.zero_grad();
}

}  // namespace sb
