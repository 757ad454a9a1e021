// Adam optimizer with parameter groups (lr, betas, eps per group). State (first and second moments,
// step count) lives in tensors, so it can be checkpointed bit-exactly and updated by a captured graph.
#pragma once
#include <vector>

#include "engine/tensor.h"
#include "kernels/adam.h"

namespace sb {

struct ConvTopology;

using AdamOptions = kern::AdamHyper;

class Adam {
 public:
  struct Group {
    std::vector<Tensor> params;
    std::vector<Tensor> m, v;
    // Per parameter: the element runs [begin, end) (flattened pairs) outside which its gradient is always
    // zero; empty = every element. Set by set_mask.
    std::vector<std::vector<int64_t>> runs;
    AdamOptions options;
  };

  Adam() = default;
  explicit Adam(std::vector<Tensor> params, AdamOptions options = {});
  void add_param_group(std::vector<Tensor> params, AdamOptions options = {});

  // One update of every parameter that has a gradient (others are left untouched, moments included).
  void step();
  // Declares `param` (one of this optimizer's parameters; others are ignored) a conv weight of `topo`,
  // shape (cout, cin, ksize), whose gradient is exactly zero outside the neighbour mask (the skeleton-conv
  // weight gradients write exact zeros there). The CPU update then visits the masked-in entries only
  // (~20 % of a skeleton layer): the same bits as the dense update, which leaves masked entries
  // unchanged (m = v = 0, p - lr*0/eps = p). CUDA parameters keep the dense update.
  void set_mask(const Tensor& param, const ConvTopology& topo);
  // Clears the parameters' gradients.
  void zero_grad();

  const std::vector<Group>& groups() const { return groups_; }
  std::vector<Group>& groups() { return groups_; }
  // The number of steps taken, a one-element int64 tensor (read it only for logging/checkpoints).
  const Tensor& step_count() const { return step_; }

 private:
  std::vector<Group> groups_;
  Tensor step_ = zeros({1}, DType::I64);
};

}  // namespace sb
