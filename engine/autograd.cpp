// The autograd engine: graph recording, numerics checks, and the reverse sweep (engine/autograd.h).
#include "engine/autograd.h"

#include <atomic>
#include <cstdlib>
#include <map>
#include <queue>
#include <unordered_map>
#include <unordered_set>

#include "engine/ops.h"
#include "kernels/elementwise.h"

namespace sb {

namespace {
thread_local bool g_grad_enabled = true;
std::atomic<uint64_t> g_sequence{0};

std::atomic<int> g_numerics{-1};  // -1: not yet read from the environment

bool numerics_enabled() {
  int v = g_numerics.load(std::memory_order_relaxed);
  if (v < 0) {
    const char* e = std::getenv("SKELBLEND_CHECK_NUMERICS");
    v = (e && *e && std::string(e) != "0") ? 1 : 0;
    g_numerics.store(v);
  }
  return v == 1;
}
}  // namespace

void set_check_numerics(bool on) { g_numerics.store(on ? 1 : 0); }
bool check_numerics_enabled() { return numerics_enabled(); }

bool GradMode::enabled() { return g_grad_enabled; }
void GradMode::set(bool on) { g_grad_enabled = on; }

bool needs_grad(std::initializer_list<const Tensor*> inputs) {
  if (!GradMode::enabled()) return false;
  for (auto* t : inputs)
    if (t && t->defined() && t->requires_grad()) return true;
  return false;
}
bool needs_grad(const std::vector<Tensor>& inputs) {
  if (!GradMode::enabled()) return false;
  for (auto& t : inputs)
    if (t.defined() && t.requires_grad()) return true;
  return false;
}

void check_numerics(const char* op, const Tensor& out, const std::vector<Tensor>& inputs) {
  if (!numerics_enabled() || !out.defined() || out.dtype() == DType::I64) return;
  Tensor c = out.contiguous();
  const bool gpu = c.device() == Device::CUDA;  // the GPU count synchronises: a debugging mode
  const int64_t bad = c.dtype() == DType::F32 ? (gpu ? kern::gpu::count_nonfinite(c.numel(), c.data<float>())
                                                     : kern::count_nonfinite(c.numel(), c.data<float>()))
                                              : (gpu ? kern::gpu::count_nonfinite(c.numel(), c.data<double>())
                                                     : kern::count_nonfinite(c.numel(), c.data<double>()));
  if (bad == 0) return;
  std::string ins;
  for (auto& t : inputs) ins += (ins.empty() ? "" : ", ") + (t.defined() ? t.describe() : std::string("-"));
  SB_FAIL("[{}] produced {} NaN/Inf value(s) in its output {} (inputs: {}) (SKELBLEND_CHECK_NUMERICS)", op, bad,
          out.describe(), ins);
}

Tensor record(const char* op, Tensor out, const std::vector<Tensor>& inputs, BackwardFn fn) {
  check_numerics(op, out, inputs);
  if (!needs_grad(inputs)) return out;
  auto node = std::make_shared<Node>();
  node->name = op;
  node->sequence = ++g_sequence;
  node->backward = std::move(fn);
  node->next.resize(inputs.size());
  node->input_shapes.resize(inputs.size());
  for (size_t i = 0; i < inputs.size(); ++i) {
    const Tensor& in = inputs[i];
    if (!in.defined()) continue;
    node->input_shapes[i] = in.shape();
    if (!in.requires_grad()) continue;
    if (in.grad_fn())
      node->next[i].node = in.grad_fn();
    else
      node->next[i].leaf = in.impl_ptr();
  }
  // `out` may share its impl with nothing else: ops always build fresh results.
  out.impl().grad_fn = std::move(node);
  out.impl().requires_grad = true;
  return out;
}

namespace {

struct Sweep {
  // Gradient buffers of nodes (w.r.t. the node's output) and of leaves.
  std::unordered_map<Node*, Tensor> node_grad;
  std::unordered_map<TensorImpl*, Tensor> leaf_grad;
  std::vector<TensorImpl*> leaf_order;  // first-touch order, so accumulation order never depends on addresses
  Tensor& leaf(TensorImpl* l) {
    auto it = leaf_grad.find(l);
    if (it == leaf_grad.end()) {
      leaf_order.push_back(l);
      it = leaf_grad.emplace(l, Tensor()).first;
    }
    return it->second;
  }
};

Tensor accumulate(const Tensor& a, const Tensor& b) {
  if (!a.defined()) return b;
  if (!b.defined()) return a;
  return ops::add(a, b);
}

Tensor seed_for(const Tensor& out, const Tensor& g) {
  if (g.defined()) {
    SB_CHECK(g.shape() == out.shape(), "[autograd] grad_output {} does not match output {}", g.describe(),
             out.describe());
    return g;
  }
  SB_CHECK(out.numel() == 1, "[autograd] a grad_output is needed for a non-scalar output {}", out.describe());
  return ones(out.shape(), out.dtype(), out.device());
}

// Runs the reverse sweep from the outputs. When `targets` is non-null only nodes that lead to a target
// run, and the gradients of the targets are captured; otherwise every reachable leaf accumulates .grad.
void run_sweep(const std::vector<Tensor>& outputs, const std::vector<Tensor>& grad_outputs, bool create_graph,
               const std::unordered_set<Node*>* target_nodes, const std::unordered_set<TensorImpl*>* target_leaves,
               Sweep& sw) {
  GradModeGuard mode(create_graph);
  std::vector<Node*> roots;
  for (size_t i = 0; i < outputs.size(); ++i) {
    const Tensor& o = outputs[i];
    SB_CHECK(o.defined(), "[autograd] undefined output");
    Tensor g = seed_for(o, i < grad_outputs.size() ? grad_outputs[i] : Tensor());
    if (o.grad_fn()) {
      Node* n = o.grad_fn().get();
      sw.node_grad[n] = accumulate(sw.node_grad[n], g);
      roots.push_back(n);
    } else if (o.requires_grad()) {
      Tensor& buf = sw.leaf(o.impl_ptr().get());
      buf = accumulate(buf, g);
    }
  }
  // Dependency counts over the reachable graph, and (with targets) which nodes lead to a target.
  std::unordered_map<Node*, int> deps;
  std::unordered_map<Node*, bool> useful;
  std::vector<Node*> stack(roots.begin(), roots.end());
  std::unordered_set<Node*> seen(roots.begin(), roots.end());
  std::vector<Node*> order;  // discovery order, for the usefulness pass
  while (!stack.empty()) {
    Node* n = stack.back();
    stack.pop_back();
    order.push_back(n);
    for (auto& e : n->next) {
      if (!e.node) continue;
      deps[e.node.get()]++;
      if (seen.insert(e.node.get()).second) stack.push_back(e.node.get());
    }
  }
  if (target_nodes) {
    // A node is useful if it is a target, or an edge leads to a useful node or a target leaf. Iterate in
    // decreasing sequence (parents before children has larger sequence), so process children first.
    std::vector<Node*> by_seq(order);
    std::sort(by_seq.begin(), by_seq.end(), [](Node* a, Node* b) { return a->sequence < b->sequence; });
    for (Node* n : by_seq) {
      bool u = false;
      for (auto& e : n->next) {
        if (e.node && useful[e.node.get()]) u = true;
        if (e.node && target_nodes->count(e.node.get())) u = true;
        if (!e.node) {
          auto l = e.leaf.lock();
          if (l && target_leaves->count(l.get())) u = true;
        }
      }
      useful[n] = u;
    }
  }
  auto cmp = [](Node* a, Node* b) { return a->sequence < b->sequence; };
  std::priority_queue<Node*, std::vector<Node*>, decltype(cmp)> ready(cmp);
  for (Node* r : seen)
    if (deps[r] == 0) ready.push(r);
  std::unordered_set<Node*> queued;
  while (!ready.empty()) {
    Node* n = ready.top();
    ready.pop();
    if (!queued.insert(n).second) continue;
    Tensor g = sw.node_grad[n];
    const bool run = g.defined() && (!target_nodes || useful[n]);
    std::vector<Tensor> grads;
    if (run) {
      grads = n->backward(g);
      SB_CHECK(grads.size() == n->next.size(), "[autograd] backward of {} returned {} gradients for {} inputs", n->name,
               grads.size(), n->next.size());
    }
    // Targets keep their buffers; other buffers are freed as soon as they have been consumed.
    if (!target_nodes || !target_nodes->count(n)) sw.node_grad.erase(n);
    for (size_t i = 0; i < n->next.size(); ++i) {
      Edge& e = n->next[i];
      if (run && grads[i].defined()) {
        SB_CHECK(grads[i].shape() == n->input_shapes[i], "[autograd] backward of {} gave gradient {} for input {}",
                 n->name, grads[i].describe(), shape_str(n->input_shapes[i]));
        if (e.node) {
          Tensor& buf = sw.node_grad[e.node.get()];
          buf = accumulate(buf, grads[i]);
        } else if (auto l = e.leaf.lock()) {
          Tensor& buf = sw.leaf(l.get());
          buf = accumulate(buf, grads[i]);
        }
      }
      if (e.node && --deps[e.node.get()] == 0) ready.push(e.node.get());
    }
  }
}

}  // namespace

std::vector<Tensor> grad(const std::vector<Tensor>& outputs, const std::vector<Tensor>& inputs,
                         const std::vector<Tensor>& grad_outputs, bool create_graph, bool allow_unused) {
  std::unordered_set<Node*> tnodes;
  std::unordered_set<TensorImpl*> tleaves;
  for (auto& in : inputs) {
    SB_CHECK(in.defined() && in.requires_grad(), "[grad] every input must require gradients, got {}", in.describe());
    if (in.grad_fn())
      tnodes.insert(in.grad_fn().get());
    else
      tleaves.insert(in.impl_ptr().get());
  }
  Sweep sw;
  run_sweep(outputs, grad_outputs, create_graph, &tnodes, &tleaves, sw);
  std::vector<Tensor> result;
  for (auto& in : inputs) {
    Tensor g;
    if (in.grad_fn()) {
      auto it = sw.node_grad.find(in.grad_fn().get());
      if (it != sw.node_grad.end()) g = it->second;
    } else {
      auto it = sw.leaf_grad.find(in.impl_ptr().get());
      if (it != sw.leaf_grad.end()) g = it->second;
    }
    if (!g.defined() && !allow_unused) g = zeros_like(in);
    if (g.defined() && !create_graph) g = g.detach();
    result.push_back(g);
  }
  return result;
}

void backward(const std::vector<Tensor>& outputs, const std::vector<Tensor>& grad_outputs, bool create_graph) {
  Sweep sw;
  run_sweep(outputs, grad_outputs, create_graph, nullptr, nullptr, sw);
  GradModeGuard mode(create_graph);
  for (TensorImpl* leaf : sw.leaf_order) {
    const Tensor& g = sw.leaf_grad[leaf];
    if (!g.defined()) continue;
    Tensor gg = create_graph ? g : g.detach();
    if (leaf->grad) {
      leaf->grad = ops::add(Tensor(leaf->grad), gg).impl_ptr();
    } else {
      leaf->grad = (create_graph ? gg : gg.clone()).impl_ptr();
    }
  }
}

}  // namespace sb
