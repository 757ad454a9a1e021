// Adam optimizer with parameter groups (lr, betas, eps per group). State (first and second moments,
// step count) lives in tensors, so it can be checkpointed bit-exactly and updated by a captured graph.
// A step updates each group with one multi-tensor kernel (kernels/adam.h adam_update_multi: one launch
// on the GPU) over a table of the group's tensors built at the group's first step and kept while its
// parameters and moments stay the same tensors; checked against per-tensor steps, bit for bit, by
// tests/engine/test_adam_masked.cpp.
#pragma once
#include <memory>
#include <vector>

#include "engine/tensor.h"
#include "kernels/adam.h"

namespace sb {

struct ConvTopology;
struct AdamTables;  // engine/adam.cpp: a group's multi-tensor tables

using AdamOptions = kern::AdamHyper;

class Adam {
 public:
  struct Group {
    std::vector<Tensor> params;
    std::vector<Tensor> m, v;
    // Per parameter: the element runs [begin, end) (flattened pairs) outside which its gradient is always
    // zero; empty = every element. Set by set_mask.
    std::vector<std::vector<int64_t>> runs;
    // Per parameter: a second term of its gradient for the next step (add_gradient_term), or undefined.
    std::vector<Tensor> addends;
    AdamOptions options;
    // The multi-tensor table (kernels/adam.h AdamTable) with the tensors it was built from; rebuilt by
    // step() when any of them changes (outside a CUDA-graph capture: one there falls back to per-tensor
    // updates, the same bits, since an upload cannot be captured).
    std::shared_ptr<AdamTables> table;
  };

  Adam() = default;
  explicit Adam(std::vector<Tensor> params, AdamOptions options = {});
  void add_param_group(std::vector<Tensor> params, AdamOptions options = {});

  // One update of every parameter that has a gradient (others are left untouched, moments included).
  // Clears the second gradient terms.
  void step();
  // Makes `addend` a second term of `param`'s gradient (param: one of this optimizer's parameters) for
  // the next step: it updates with grad + addend, the bits of setting the gradient to add(grad, addend),
  // without an add kernel of its own (kernels/adam.h, adam_update_multi's g2). Without a gradient the
  // addend is the gradient. Cleared by step() and zero_grad().
  void add_gradient_term(const Tensor& param, const Tensor& addend);
  // The same update through one adam_update launch per parameter (true), or the multi-tensor kernel per
  // group (false, the default): the reference the tests compare the multi-tensor update with.
  void set_per_tensor(bool on) { per_tensor_ = on; }
  // Declares `param` (one of this optimizer's parameters; others are ignored) a conv weight of `topo`,
  // shape (cout, cin, ksize), whose gradient is exactly zero outside the neighbour mask (the skeleton-conv
  // weight gradients write exact zeros there). The CPU update then visits the masked-in entries only
  // (~20 % of a skeleton layer): the same bits as the dense update, which leaves masked entries
  // unchanged (m = v = 0, p - lr*0/eps = p). CUDA parameters keep the dense update.
  void set_mask(const Tensor& param, const ConvTopology& topo);
  // Clears the parameters' gradients and the second terms.
  void zero_grad();

  const std::vector<Group>& groups() const { return groups_; }
  std::vector<Group>& groups() { return groups_; }
  // The number of steps taken, a one-element int64 tensor (read it only for logging/checkpoints).
  const Tensor& step_count() const { return step_; }

 private:
  bool step_multi(Group& grp);
  void step_per_tensor(Group& grp);
  std::vector<Group> groups_;
  Tensor step_ = zeros({1}, DType::I64);
  bool per_tensor_ = false;
};

}  // namespace sb
