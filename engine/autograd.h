// Reverse-mode autograd over a recorded graph (the "tape"): every op that sees an input requiring
// gradients attaches a Node whose backward is written with engine ops, so the gradient it returns is
// itself differentiable (create_graph) — which the critic's gradient penalty needs.
// Nodes run in reverse creation order (highest sequence number first), so gradient accumulation order,
// and therefore every bit, is deterministic.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/tensor.h"

namespace sb {

using BackwardFn = std::function<std::vector<Tensor>(const Tensor& grad_output)>;

struct Edge {
  std::shared_ptr<Node> node;      // the producing op of a non-leaf input
  std::weak_ptr<TensorImpl> leaf;  // a leaf input that requires grad (weak: the graph never keeps leaves alive)
  bool is_leaf() const { return !node && !leaf.expired(); }
};

struct Node {
  std::string name;
  uint64_t sequence = 0;
  std::vector<Edge> next;  // one per input (an empty edge where the input needs no gradient)
  std::vector<Shape> input_shapes;
  BackwardFn backward;  // returns one gradient per input (undefined = zero / not needed)
};

// Gradient recording switch (thread-local), on by default.
struct GradMode {
  static bool enabled();
  static void set(bool on);
};
class NoGradGuard {
 public:
  NoGradGuard() : prev_(GradMode::enabled()) { GradMode::set(false); }
  ~NoGradGuard() { GradMode::set(prev_); }

 private:
  bool prev_;
};
class GradModeGuard {
 public:
  explicit GradModeGuard(bool on) : prev_(GradMode::enabled()) { GradMode::set(on); }
  ~GradModeGuard() { GradMode::set(prev_); }

 private:
  bool prev_;
};

// True when an op on these inputs must record a node.
bool needs_grad(std::initializer_list<const Tensor*> inputs);
bool needs_grad(const std::vector<Tensor>& inputs);

// Attaches a node computing `fn` to `out` when recording is on and any input requires grad; also runs
// the SKELBLEND_CHECK_NUMERICS check. Returns out.
Tensor record(const char* op, Tensor out, const std::vector<Tensor>& inputs, BackwardFn fn);
// SKELBLEND_CHECK_NUMERICS=1 turns on a NaN/Inf check of every op's output; this overrides it.
void set_check_numerics(bool on);
bool check_numerics_enabled();

// Only the numerics check (for ops that never record, e.g. constants).
void check_numerics(const char* op, const Tensor& out, const std::vector<Tensor>& inputs);

// d(sum_i <grad_outputs_i, outputs_i>)/d inputs. Undefined grad_outputs mean ones (scalar outputs).
// create_graph records the backward pass so the result can be differentiated again. allow_unused
// returns an undefined tensor for an input the outputs do not depend on (otherwise: zeros).
std::vector<Tensor> grad(const std::vector<Tensor>& outputs, const std::vector<Tensor>& inputs,
                         const std::vector<Tensor>& grad_outputs = {}, bool create_graph = false,
                         bool allow_unused = false);

// Accumulates gradients into every reachable leaf's .grad().
void backward(const std::vector<Tensor>& outputs, const std::vector<Tensor>& grad_outputs = {},
              bool create_graph = false);

}  // namespace sb
