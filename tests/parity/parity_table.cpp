// The kernel parity table (tests/parity/parity_table.h says what a case is and how it is run): one block
// per kernel family, in the order of kernels/kernel_list.h's families, each kernel with its generator,
// shapes and stated tolerance. Tolerances (Output::tol, relative and norm-wise unless 0):
//   0 (bit-identical)  a copy, a comparison, a single IEEE operation per element (+ - * / sqrt), a max,
//                      an integer, a uniform draw
//   1e-12 / 1e-5       float64 / float32 where sums run in another order on the card, or where the
//                      device's exp/log/tanh/pow round differently from the host's
//   normal draws       float64 1e-15 (and 4e-15 per element), float32 1e-6 (and one ulp per element)
// Inputs are random and non-zero; outputs start poisoned (tests/parity/parity_table.h); every kernel of
// every family list has a case (checked by tests/parity/test_parity.cpp).
#include "parity/parity_table.h"

#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "kernels/adam.h"
#include "kernels/contact_loss.h"
#include "kernels/elementwise.h"
#include "kernels/gradient_penalty.h"
#include "kernels/index_linalg.h"
#include "kernels/modulate.h"
#include "kernels/pad.h"
#include "kernels/random.h"
#include "kernels/reduce.h"
#include "kernels/resample.h"
#include "kernels/segment_reduce.h"
#include "kernels/skeleton_conv.h"
#include "parity/host_twins.h"

namespace sb::test::parity {

using namespace sb::kern;

// The call `call` (a kernel of kernels/<family>.h with its arguments) on b's Impl: the CPU kernel, its CUDA
// twin, or (SB_ON_HD) the host twin of a host/device kernel (tests/parity/host_twins.h).
#define SB_ON(b, call) ((b).cuda() ? ::sb::kern::gpu::call : ::sb::kern::call)
#define SB_ON_HD(b, call) ((b).impl() == Impl::Host ? host::call : SB_ON(b, call))

const char* impl_name(Impl i) { return i == Impl::Cpu ? "cpu" : i == Impl::Cuda ? "cuda" : "host twin"; }

kern::Segments Backend::segments(const std::vector<int64_t>& len) {
  auto l = std::make_shared<std::vector<int64_t>>(len);
  auto s = std::make_shared<std::vector<int64_t>>(len.size(), 0);
  for (size_t k = 1; k < len.size(); ++k) (*s)[k] = (*s)[k - 1] + len[k - 1];
  keep_.push_back(l);
  keep_.push_back(s);
  kern::Segments t{static_cast<int64_t>(len.size()), l->data(), s->data(), total_of(len)};
  if (cuda()) {
    t.d_len = in(*l);
    t.d_start = in(*s);
  }
  return t;
}

kern::SkelConvGeom Backend::geometry(const Topology& t) {
  auto keep = std::make_shared<Topology>(t);
  keep_.push_back(keep);
  kern::SkelConvGeom g = keep->host();
  if (cuda()) {
    g.d_nbr_ptr = in(keep->ptr);
    g.d_nbr_idx = in(keep->idx);
    g.d_rev_ptr = in(keep->rptr);
    g.d_rev_idx = in(keep->ridx);
  }
  return g;
}

namespace {

template <class T>
constexpr double sum_tol() {
  return parity_tol<T>();
}
template <class T>
std::string tname() {
  return std::is_same<T, float>::value ? "float32" : std::is_same<T, double>::value ? "float64" : "int64";
}

// Sets the fields of an output that compare it beyond the norm-wise bound.
Output same_as(Output o, std::string other) {
  o.same_as = std::move(other);
  return o;
}
Output untouched(Output o) {
  o.untouched = true;
  return o;
}

struct Table {
  std::vector<Case> cases;
  void add(std::string family, std::vector<std::string> kernels, std::string name, std::string shape, bool host,
           std::function<Outputs(Backend&)> run) {
    cases.push_back({std::move(family), std::move(kernels), std::move(name), std::move(shape), host, std::move(run)});
  }
};

// ---- adam -------------------------------------------------------------------------------------------

template <class T>
void adam_cases(Table& t) {
  for (int64_t n : {int64_t(0), int64_t(1), int64_t(4099), int64_t(1000003)}) {
    const unsigned seed = std::is_same<T, double>::value ? 600 : 700;
    t.add("adam", {"adam_update", "increment_step"}, "three steps " + tname<T>(), "n " + std::to_string(n), true,
          [n, seed](Backend& b) {
            AdamHyper h;
            h.lr = 1e-3;
            // Non-zero moments (v >= 0) so every term of the update takes part from the first step.
            T* p = b.in(random_vec<T>(n, seed));
            T* m = b.in(random_vec<T>(n, seed + 1, -0.1, 0.1));
            T* v = b.in(random_vec<T>(n, seed + 2, 0.0, 0.01));
            int64_t* step = b.in(std::vector<int64_t>{0});
            Outputs out;
            for (int s = 1; s <= 3; ++s) {
              const T* g = b.in(random_vec<T>(n, seed + 10 + s, -2.0, 2.0));
              if (b.cuda())
                gpu::increment_step(step);
              else
                *step += 1;  // the CPU increments its step tensor in place
              SB_ON_HD(b, adam_update<T>(n, p, g, m, v, step, h));
              const std::string at = " after step " + std::to_string(s);
              out.push_back(b.result("m" + at, m, n, sum_tol<T>()));
              out.push_back(b.result("v" + at, v, n, sum_tol<T>()));
              out.push_back(b.result("p" + at, p, n, sum_tol<T>()));
              out.push_back(b.result("step" + at, step, 1, 0.0));
            }
            return out;
          });
  }
}

// ---- contact_loss -----------------------------------------------------------------------------------

// The chains of a tree's contacts (root first), as the engine builds them.
kern::ContactChains contact_chains(const std::vector<int>& parents, const std::vector<int>& contacts, bool paper,
                                   bool rows) {
  kern::ContactChains g;
  g.joints = static_cast<int64_t>(parents.size());
  g.contacts = static_cast<int>(contacts.size());
  g.paper_form = paper;
  g.rows_layout = rows;
  for (size_t c = 0; c < contacts.size(); ++c) {
    std::vector<int> up;
    for (int j = contacts[c]; j >= 0; j = parents[static_cast<size_t>(j)]) up.push_back(j);
    g.path_len[c] = static_cast<int>(up.size());
    for (size_t i = 0; i < up.size(); ++i) g.path[c][i] = up[up.size() - 1 - i];
  }
  return g;
}

template <class T>
void contact_loss_cases(Table& t) {
  // A 17-joint humanoid with four foot contacts; the same tree with a contact on the root (an empty chain).
  const std::vector<int> parents = {-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 10, 13, 10, 15};
  const std::vector<std::vector<int>> contact_sets = {{3, 4, 7, 8}, {0, 4}};
  for (const auto& contacts : contact_sets)
    for (const std::vector<int64_t>& lens : std::vector<std::vector<int64_t>>{{1, 2, 7, 600, 33}, {1}, {1025}})
      for (bool paper : {false, true})
        for (bool rows : {true, false}) {
          if (contacts.size() == 2 && lens.size() != 5) continue;  // the root contact once per form and layout
          const kern::ContactChains g = contact_chains(parents, contacts, paper, rows);
          t.add("contact_loss", {"contact_loss_forward", "contact_loss_backward"},
                std::string(paper ? "paper " : "every_stage ") + (rows ? "rows " : "columns ") + tname<T>(),
                "contacts " + std::to_string(contacts.size()) + " lengths " + join(lens), false, [g, lens](Backend& b) {
                  const int64_t count = static_cast<int64_t>(lens.size()), total = total_of(lens);
                  const size_t n = static_cast<size_t>(g.channels() * total),
                               nl = static_cast<size_t>(total * g.contacts * 3);
                  const kern::Segments s = b.segments(lens);
                  const T* f = b.in(nonzero<T>(n, 40));
                  const T* off = b.in(nonzero<T>(static_cast<size_t>(count * g.joints * 3), 41, -0.4, 0.4));
                  T *local = b.out<T>(nl), *seg = b.out<T>(static_cast<size_t>(count)), *out = b.out<T>(1);
                  T* gf = b.out<T>(n);
                  SB_ON(b, contact_loss_forward<T>(g, s, f, off, T(0.5), local, seg, out));
                  SB_ON(b, contact_loss_backward<T>(g, s, f, off, local, b.in(std::vector<T>{T(1.5)}), T(0.5), gf));
                  return Outputs{b.result("local", local, nl, sum_tol<T>()),
                                 b.result("segment losses", seg, static_cast<size_t>(count), sum_tol<T>()),
                                 b.result("loss", out, 1, sum_tol<T>()), b.result("gradient", gf, n, sum_tol<T>())};
                });
        }
}

// adam_update_multi: a group of tensors of ragged sizes (empty, one element, odd, one chunk and one
// element past it, several chunks), one without a gradient, three steps; on each backend the same bits
// as adam_update applied tensor by tensor (the gradient-less tensor's copy is never stepped, so its
// state must come back as it went in). Every third tensor's gradient comes in two terms in steps 1 and 3
// (the per-tensor copy gets their sum, added on the host). The second group has more tensors than one
// launch window of kernels/cuda/adam.cu holds.
template <class T>
void adam_multi_cases(Table& t) {
  const std::vector<std::vector<int64_t>> groups = {{1, 7, 0, 2048, 2049, 4099, 1, 70001, 3},
                                                    std::vector<int64_t>(300, 0)};
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    std::vector<int64_t> sizes = groups[gi];
    if (gi == 1)
      for (size_t i = 0; i < sizes.size(); ++i) sizes[i] = static_cast<int64_t>(1 + (i * 37) % 11);
    const size_t skip = gi == 0 ? 5 : 130;  // the tensor without a gradient
    const unsigned seed = (std::is_same<T, double>::value ? 800 : 900) + 50 * static_cast<unsigned>(gi);
    t.add("adam", {"adam_update_multi", "adam_update", "increment_step"}, "multi-tensor, three steps " + tname<T>(),
          std::to_string(sizes.size()) + " tensors", true, [sizes, skip, seed](Backend& b) {
            AdamHyper h;
            h.lr = 1e-3;
            const size_t k = sizes.size();
            // Two copies of every state: one stepped by adam_update_multi, one tensor by tensor.
            std::vector<AdamSlot<T>> multi(k), each(k);
            for (size_t i = 0; i < k; ++i) {
              const size_t n = static_cast<size_t>(sizes[i]);
              const unsigned s = seed + 3 * static_cast<unsigned>(i);
              for (auto* slot : {&multi[i], &each[i]}) {
                slot->p = b.in(random_vec<T>(n, s));
                slot->m = b.in(random_vec<T>(n, s + 1, -0.1, 0.1));
                slot->v = b.in(random_vec<T>(n, s + 2, 0.0, 0.01));
                slot->n = sizes[i];
              }
            }
            std::vector<int64_t> cs(k + 1);
            adam_chunk_starts<T>(static_cast<int64_t>(k), multi.data(), cs.data());
            AdamTable<T> table;
            table.count = static_cast<int64_t>(k);
            table.slots = multi.data();
            table.chunk_start = cs.data();
            if (b.cuda()) {
              table.d_slots = b.in(multi);
              table.d_chunk_start = b.in(cs);
            }
            int64_t* step = b.in(std::vector<int64_t>{0});
            Outputs out;
            for (int st = 1; st <= 3; ++st) {
              std::vector<const T*> g(k, nullptr), g2(k, nullptr), sum(k, nullptr);
              for (size_t i = 0; i < k; ++i) {
                if (i == skip) continue;
                const size_t n = static_cast<size_t>(sizes[i]);
                const std::vector<T> gi = random_vec<T>(n, seed + 1000 + 7 * st + 3 * i, -2.0, 2.0);
                g[i] = sum[i] = b.in(gi);
                if (st != 2 && i % 3 == 0) {
                  const std::vector<T> gj = random_vec<T>(n, seed + 2000 + 7 * st + 3 * i, -1.0, 1.0);
                  std::vector<T> s(n);
                  for (size_t e = 0; e < n; ++e) s[e] = gi[e] + gj[e];
                  g2[i] = b.in(gj);
                  sum[i] = b.in(s);
                }
              }
              if (b.cuda())
                gpu::increment_step(step);
              else
                *step += 1;
              SB_ON_HD(b, adam_update_multi<T>(table, g.data(), st == 2 ? nullptr : g2.data(), step, h));
              for (size_t i = 0; i < k; ++i)
                if (g[i]) SB_ON_HD(b, adam_update<T>(sizes[i], each[i].p, sum[i], each[i].m, each[i].v, step, h));
            }
            // Every tensor's final state (the gradient-less one included: it must equal its start).
            for (size_t i = 0; i < k; ++i) {
              const size_t n = static_cast<size_t>(sizes[i]);
              const std::string at = " of tensor " + std::to_string(i);
              for (int f = 0; f < 3; ++f) {
                const char* name = f == 0 ? "p" : f == 1 ? "m" : "v";
                T* mp = f == 0 ? multi[i].p : f == 1 ? multi[i].m : multi[i].v;
                T* ep = f == 0 ? each[i].p : f == 1 ? each[i].m : each[i].v;
                out.push_back(b.result(std::string(name) + at, mp, n, sum_tol<T>()));
                out.push_back(same_as(b.result(std::string(name) + at + " per tensor", ep, n, sum_tol<T>()),
                                      std::string(name) + at));
              }
            }
            out.push_back(b.result("step", step, 1, 0.0));
            return out;
          });
  }
}

// ---- elementwise ------------------------------------------------------------------------------------

struct UnaryCase {
  UnaryOp op;
  const char* name;
  double p;
  bool positive;  // inputs in [0.1, 2] (log, sqrt, fractional powers)
  bool exact;     // a single IEEE operation (or comparisons/copies): the bits must match
};

const std::vector<UnaryCase> kUnaryCases = {
    {UnaryOp::Neg, "Neg", 0.0, false, true},
    {UnaryOp::Abs, "Abs", 0.0, false, true},
    {UnaryOp::Exp, "Exp", 0.0, false, false},
    {UnaryOp::Log, "Log", 0.0, true, false},
    {UnaryOp::Sqrt, "Sqrt", 0.0, true, true},  // correctly rounded on both sides
    {UnaryOp::Sigmoid, "Sigmoid", 0.0, false, false},
    {UnaryOp::Tanh, "Tanh", 0.0, false, false},
    {UnaryOp::Square, "Square", 0.0, false, true},
    {UnaryOp::LeakyRelu, "LeakyRelu", 0.2, false, true},
    {UnaryOp::LeakyMask, "LeakyMask", 0.2, false, true},
    {UnaryOp::PowScalar, "PowScalar 2", 2.0, false, true},  // x * x
    {UnaryOp::PowScalar, "PowScalar 1.7", 1.7, true, false},
    {UnaryOp::AddScalar, "AddScalar", 0.37, false, true},
    {UnaryOp::MulScalar, "MulScalar", -1.3, false, true},
    {UnaryOp::RsubScalar, "RsubScalar", 0.61, false, true},
    {UnaryOp::ClampMin, "ClampMin", 0.25, false, true},
    {UnaryOp::StepGt, "StepGt", 0.25, false, true},
    {UnaryOp::ReciprocalOrZero, "ReciprocalOrZero", 0.0, false, true},
    {UnaryOp::Sign, "Sign", 0.0, false, true},
};

// One binary/where operand: its shape-aligned strides and the storage they index.
struct Operand {
  std::vector<int64_t> stride;
  int64_t storage;
};
struct StridedCase {
  const char* what;
  std::vector<int64_t> shape;
  Operand a, b;
};

template <class T>
void elementwise_cases(Table& t) {
  const double ttol = std::is_same<T, float>::value ? 1e-5 : 1e-12;
  for (const UnaryCase& c : kUnaryCases)
    for (int64_t n : {int64_t(0), int64_t(1), int64_t(257), int64_t(10007)})
      t.add("elementwise", {"unary"}, std::string("unary ") + c.name + " " + tname<T>(), "n " + std::to_string(n), true,
            [c, n, ttol](Backend& b) {
              std::vector<T> x = c.positive ? random_vec<T>(n, 11 + n, 0.1, 2.0) : random_vec<T>(n, 11 + n);
              // Exact zeros and the threshold itself for the piecewise ops (ReciprocalOrZero, Sign at 0).
              if (!c.positive && n > 2) {
                x[1] = T(0);
                x[n / 2] = static_cast<T>(c.p);
              }
              T* y = b.out<T>(n);
              SB_ON_HD(b, unary<T>(c.op, n, b.in(x), y, c.p));
              return Outputs{b.result("y", y, n, c.exact ? 0.0 : ttol)};
            });

  // Non-contiguous operands: a 0-stride (broadcast) dimension, a transposed operand, a scalar broadcast
  // over a ragged length, 0-d, and an empty shape.
  const std::vector<StridedCase> binary_shapes = {
      {"b broadcast along the middle axis",
       {4, 5, 37},
       {contiguous_strides({4, 5, 37}), 4 * 5 * 37},
       {{37, 0, 1}, 4 * 37}},
      {"a a broadcast row, b transposed", {6, 43}, {{0, 1}, 43}, {{1, 6}, 43 * 6}},
      {"b a broadcast scalar", {10007}, {{1}, 10007}, {{0}, 1}},
      {"0-d", {}, {{}, 1}, {{}, 1}},
      {"empty", {0, 5}, {{5, 1}, 0}, {{0, 1}, 5}},
  };
  for (const StridedCase& c : binary_shapes)
    for (BinaryOp op : {BinaryOp::Add, BinaryOp::Sub, BinaryOp::Mul, BinaryOp::Div}) {
      const char* opn[] = {"Add", "Sub", "Mul", "Div"};
      t.add("elementwise", {"binary"},
            std::string("binary ") + opn[static_cast<int>(op)] + " " + c.what + " " + tname<T>(),
            "shape (" + join(c.shape) + ") strides a (" + join(c.a.stride) + ") b (" + join(c.b.stride) + ")", true,
            [c, op](Backend& b) {
              const int ndim = static_cast<int>(c.shape.size());
              const int64_t n = numel(c.shape);
              const T* a = b.in(random_vec<T>(c.a.storage, 21 + n));
              const T* bb = b.in(random_vec<T>(c.b.storage, 22 + n, 0.5, 2.0));  // non-zero divisors
              T* out = b.out<T>(n);
              SB_ON_HD(b, binary<T>(op, ndim, c.shape.data(), a, c.a.stride.data(), bb, c.b.stride.data(), out));
              return Outputs{b.result("out", out, n, 0.0)};
            });
    }

  // where: the mask broadcast along the last axis, a contiguous, b transposed from a contiguous (29, 7, 3);
  // and a single element.
  struct WhereCase {
    std::vector<int64_t> shape, sm, sa, sb;
    int64_t nm;
  };
  for (const WhereCase& c : {WhereCase{{3, 7, 29}, {7, 1, 0}, {203, 29, 1}, {1, 3, 21}, 21},
                             WhereCase{{1}, {1}, {1}, {1}, 1}, WhereCase{{0, 4}, {4, 1}, {4, 1}, {4, 1}, 0}})
    t.add("elementwise", {"where"}, "where " + tname<T>(),
          "shape (" + join(c.shape) + ") strides mask (" + join(c.sm) + ") b (" + join(c.sb) + ")", false,
          [c](Backend& b) {
            const int64_t n = numel(c.shape);
            std::vector<T> mask = random_vec<T>(c.nm, 31);
            for (auto& v : mask) v = v > T(0) ? T(1) : T(0);
            T* out = b.out<T>(n);
            SB_ON(b, where<T>(static_cast<int>(c.shape.size()), c.shape.data(), b.in(mask), c.sm.data(),
                              b.in(random_vec<T>(n, 32)), c.sa.data(), b.in(random_vec<T>(n, 33)), c.sb.data(), out));
            return Outputs{b.result("out", out, n, 0.0)};
          });

  for (int64_t n : {int64_t(0), int64_t(1), int64_t(257), int64_t(10007)})
    t.add("elementwise", {"convert"}, "convert " + tname<T>() + " to " + tname<other_float_t<T>>(),
          "n " + std::to_string(n), false, [n](Backend& b) {
            using D = other_float_t<T>;
            D* y = b.out<D>(n);
            SB_ON(b, convert<T>(n, b.in(random_vec<T>(n, 61, -1e3, 1e3)), y));
            return Outputs{b.result("dst", y, n, 0.0)};
          });

  // 524291 = 2 * 1024 * 256 + 3: more blocks than the CUDA kernel's cap of 1024, so threads stride.
  for (int64_t n : {int64_t(0), int64_t(1), int64_t(257), int64_t(10007), int64_t(524291)})
    t.add("elementwise", {"count_nonfinite"}, "count_nonfinite with planted NaN and Inf " + tname<T>(),
          "n " + std::to_string(n), false, [n](Backend& b) {
            std::vector<T> x = random_vec<T>(n, 71);
            const int64_t clean = SB_ON(b, count_nonfinite<T>(n, b.in(x)));
            const T nan = std::numeric_limits<T>::quiet_NaN(), inf = std::numeric_limits<T>::infinity();
            if (n > 0) x[0] = nan;
            if (n > 2) {
              x[n - 1] = -inf;
              x[n / 2] = inf;
              x[n / 3 + 1] = -nan;
            }
            const int64_t planted = SB_ON(b, count_nonfinite<T>(n, b.in(x)));
            return Outputs{Backend::result_of("count of a clean input", std::vector<int64_t>{clean}, 0.0),
                           Backend::result_of("count with NaN and Inf planted", std::vector<int64_t>{planted}, 0.0)};
          });
}

template <class T>
void elementwise_all_type_cases(Table& t) {
  // copy_strided: a transpose, a 3-d permutation, a 0-stride expansion, a strided 1-d slice, one element,
  // an empty shape.
  struct CopyCase {
    std::vector<int64_t> shape, ss;
    int64_t storage;
  };
  for (const CopyCase& c :
       {CopyCase{{31, 17}, {1, 31}, 17 * 31}, CopyCase{{7, 5, 6}, {1, 42, 7}, 5 * 6 * 7}, CopyCase{{9, 13}, {1, 0}, 9},
        CopyCase{{10007}, {3}, 3 * 10007}, CopyCase{{1}, {1}, 1}, CopyCase{{0, 3}, {3, 1}, 0}})
    t.add("elementwise", {"copy_strided"}, "copy_strided " + tname<T>(),
          "shape (" + join(c.shape) + ") source strides (" + join(c.ss) + ")", false, [c](Backend& b) {
            const int64_t n = numel(c.shape);
            T* dst = b.out<T>(n);
            SB_ON(b, copy_strided<T>(static_cast<int>(c.shape.size()), c.shape.data(),
                                     b.in(random_of<T>(c.storage, 41)), c.ss.data(), dst));
            return Outputs{b.result("dst", dst, n, 0.0)};
          });

  struct AxisCase {
    int64_t outer, n_src, inner, n_dst, dst_off;
  };
  for (const AxisCase& c : {AxisCase{3, 5, 7, 12, 4}, AxisCase{1, 257, 1, 300, 43}, AxisCase{10007, 1, 1, 2, 1},
                            AxisCase{2, 3, 4, 3, 0}, AxisCase{2, 0, 3, 4, 1}})
    t.add("elementwise", {"copy_into_axis"}, "copy_into_axis " + tname<T>(),
          "outer " + std::to_string(c.outer) + " n_src " + std::to_string(c.n_src) + " inner " +
              std::to_string(c.inner) + " n_dst " + std::to_string(c.n_dst) + " at " + std::to_string(c.dst_off),
          false, [c](Backend& b) {
            // The destination starts with the same distinct values on every backend, so an untouched
            // element must keep its value and a wrongly placed write shows.
            const size_t nd = static_cast<size_t>(c.outer * c.n_dst * c.inner);
            T* dst = b.in(random_of<T>(nd, 52));
            SB_ON(b, copy_into_axis<T>(c.outer, c.n_src, c.inner, b.in(random_of<T>(c.outer * c.n_src * c.inner, 51)),
                                       c.n_dst, c.dst_off, dst));
            return Outputs{b.result("dst", dst, nd, 0.0)};
          });

  // fill is CUDA only (the CPU fills in Tensor::fill_): the reference is its definition.
  for (int64_t n : {int64_t(0), int64_t(1), int64_t(257), int64_t(10007)})
    for (double v : {0.3, -2.0, 42.0})
      t.add("elementwise", {"fill"}, "fill " + std::to_string(v) + " " + tname<T>(), "n " + std::to_string(n), false,
            [n, v](Backend& b) {
              T* dst = b.out<T>(n);
              if (b.cuda())
                gpu::fill<T>(n, dst, v);
              else
                std::fill(dst, dst + n, static_cast<T>(v));
              return Outputs{b.result("dst", dst, n, 0.0)};
            });
}

// ---- gradient_penalty -------------------------------------------------------------------------------

template <class T>
void gradient_penalty_cases(Table& t) {
  for (int64_t C : {int64_t(1), int64_t(11), int64_t(261)})
    for (const std::vector<int64_t>& lens : std::vector<std::vector<int64_t>>{{3, 17, 64}, {700}, {1, 130, 5}, {1}})
      t.add("gradient_penalty", {"gradient_penalty_seed"}, "penalty and seed " + tname<T>(),
            "C " + std::to_string(C) + " lengths " + join(lens), false, [C, lens](Backend& b) {
              const int64_t count = static_cast<int64_t>(lens.size());
              const size_t n = static_cast<size_t>(C * total_of(lens));
              auto g = nonzero<T>(n, 13);
              for (int64_t c = 0; c < C; ++c) g[static_cast<size_t>(c * lens[0])] = T(0);  // a zero-norm frame
              const kern::Segments s = b.segments(lens);
              const T* dg = b.in(g);
              T *pen = b.out<T>(count), *seed = b.out<T>(n), *pen_only = b.out<T>(count), *pen_w = b.out<T>(count);
              const T* coef = b.in(nonzero<T>(count, 14, 0.5, 2.0));
              SB_ON(b, gradient_penalty_seed<T>(C, s, dg, coef, false, pen, seed));
              // The penalty alone (no coef, no seed): the same bits.
              SB_ON(b, gradient_penalty_seed<T>(C, s, dg, static_cast<const T*>(nullptr), false, pen_only,
                                                static_cast<T*>(nullptr)));
              // Weighted by coef (the fused loss), penalty only.
              SB_ON(b, gradient_penalty_seed<T>(C, s, dg, coef, true, pen_w, static_cast<T*>(nullptr)));
              const std::vector<T> seed_h = b.read(seed, n);
              std::vector<T> zero_frame;
              for (int64_t c = 0; c < C; ++c) zero_frame.push_back(seed_h[static_cast<size_t>(c * lens[0])]);
              return Outputs{b.result("penalty", pen, count, sum_tol<T>()),
                             Backend::result_of("seed", seed_h, sum_tol<T>()),
                             Backend::result_of("seed at the zero-norm frame (0 exactly)", zero_frame, 0.0),
                             same_as(b.result("penalty without seed", pen_only, count, sum_tol<T>()), "penalty"),
                             b.result("weighted penalty", pen_w, count, sum_tol<T>())};
            });
}

// ---- index_linalg -----------------------------------------------------------------------------------

template <class T>
void index_linalg_cases(Table& t) {
  struct IndexCase {
    int64_t outer, n, inner, n_idx;
  };
  auto describe = [](const IndexCase& c, const char* n) {
    return "outer " + std::to_string(c.outer) + " " + n + " " + std::to_string(c.n) + " inner " +
           std::to_string(c.inner) + " n_idx " + std::to_string(c.n_idx);
  };
  for (const IndexCase& c :
       {IndexCase{3, 11, 7, 15}, IndexCase{1, 257, 1, 10007}, IndexCase{5, 1, 3, 4}, IndexCase{2, 4, 3, 0}})
    t.add("index_linalg", {"index_select"}, "index_select " + tname<T>(), describe(c, "n_in"), false, [c](Backend& b) {
      std::vector<int64_t> idx = random_indices(c.n_idx, c.n, 501);
      if (c.n_idx > 0) {
        idx[0] = c.n - 1;
        idx[c.n_idx - 1] = 0;
      }
      const size_t total = static_cast<size_t>(c.outer * c.n_idx * c.inner);
      T* y = b.out<T>(total);
      SB_ON(b, index_select<T>(c.outer, c.n, c.inner, b.in(idx), c.n_idx,
                               b.in(random_vec<T>(c.outer * c.n * c.inner, 502)), y));
      return Outputs{b.result("y", y, total, 0.0)};
    });
  // Many sources per output (40 into 11), outputs no index reaches (zeros), one output receiving
  // everything, a ragged long axis, no sources at all (all zeros).
  for (const IndexCase& c : {IndexCase{3, 11, 7, 40}, IndexCase{2, 20, 1, 3}, IndexCase{1, 1, 5, 300},
                             IndexCase{1, 257, 3, 10007}, IndexCase{2, 5, 3, 0}})
    t.add("index_linalg", {"index_add"}, "index_add with repeated indices " + tname<T>(), describe(c, "n_out"), false,
          [c](Backend& b) {
            const size_t total = static_cast<size_t>(c.outer * c.n * c.inner);
            T* y = b.out<T>(total);
            SB_ON(b, index_add<T>(c.outer, c.n, c.inner, b.in(random_indices(c.n_idx, c.n, 601)), c.n_idx,
                                  b.in(random_vec<T>(c.outer * c.n_idx * c.inner, 602)), y));
            return Outputs{b.result("y", y, total, sum_tol<T>())};
          });
  for (const std::pair<int64_t, int64_t>& oi :
       std::vector<std::pair<int64_t, int64_t>>{{1, 1}, {5, 257}, {10007, 1}, {0, 4}})
    t.add("index_linalg", {"cross3"}, "cross3 " + tname<T>(),
          "outer " + std::to_string(oi.first) + " x 3 x inner " + std::to_string(oi.second), false, [oi](Backend& b) {
            const size_t total = static_cast<size_t>(oi.first * 3 * oi.second);
            T* c = b.out<T>(total);
            SB_ON(b,
                  cross3<T>(oi.first, oi.second, b.in(random_vec<T>(total, 701)), b.in(random_vec<T>(total, 702)), c));
            return Outputs{b.result("c", c, total, 0.0)};
          });
  struct MatCase {
    int64_t batch, m, k, n;
  };
  for (const MatCase& c : {MatCase{1, 1, 1, 1}, MatCase{3, 17, 33, 9}, MatCase{1, 33, 70, 50}, MatCase{2, 40, 300, 20},
                           MatCase{2, 3, 0, 4}, MatCase{0, 3, 4, 5}})
    t.add("index_linalg", {"matmul"}, "matmul off the tile sizes " + tname<T>(),
          "batch " + std::to_string(c.batch) + " m " + std::to_string(c.m) + " k " + std::to_string(c.k) + " n " +
              std::to_string(c.n),
          false, [c](Backend& b) {
            const size_t total = static_cast<size_t>(c.batch * c.m * c.n);
            T* y = b.out<T>(total);
            SB_ON(b, matmul<T>(c.batch, c.m, c.k, c.n, b.in(random_vec<T>(c.batch * c.m * c.k, 801)),
                               b.in(random_vec<T>(c.batch * c.k * c.n, 802)), y));
            return Outputs{b.result("c", y, total, sum_tol<T>())};
          });
}

// ---- modulate ---------------------------------------------------------------------------------------

std::string describe(const ModulateDesc& d) {
  const char* norm = d.norm == NormKind::None ? "None" : d.norm == NormKind::Instance ? "Instance" : "Batch";
  return std::string("norm ") + norm + (d.one_plus ? " SPADE" : " FiLM") +
         (d.use_given_stats ? " given-stats" : " computed-stats");
}
int64_t stats_size(const ModulateDesc& d, int64_t count) {
  return d.norm == NormKind::Instance ? count * d.channels : d.norm == NormKind::Batch ? d.channels : 0;
}

// Tables: ragged with a length-1 segment, one segment, and groups longer than a 256-thread block.
const std::vector<std::vector<int64_t>> kModulateTables = {{3, 17, 64, 1}, {40}, {300, 5, 513}};

template <class T>
void modulate_forward_case(Table& t, const std::vector<int64_t>& len, int64_t C, const ModulateDesc& d, unsigned seed,
                           bool save_stats) {
  t.add("modulate", {"modulate_forward"}, describe(d) + (save_stats ? "" : " statistics unsaved") + " " + tname<T>(),
        "C " + std::to_string(C) + " lengths " + join(len), false, [len, C, d, seed, save_stats](Backend& b) {
          const int64_t count = static_cast<int64_t>(len.size()), n = C * total_of(len);
          const int64_t ns = save_stats || d.use_given_stats ? stats_size(d, count) : 0;
          const kern::Segments s = b.segments(len);
          T *mean = nullptr, *rstd = nullptr;
          if (d.use_given_stats) {
            mean = b.in(random_vec<T>(ns, seed + 3));
            rstd = b.in(random_vec<T>(ns, seed + 4, 0.5, 2.0));
          } else {
            mean = b.out<T>(ns);
            rstd = b.out<T>(ns);
          }
          T* out = b.out<T>(n);
          SB_ON(b, modulate_forward<T>(d, s, b.in(random_vec<T>(n, seed, -2.0, 3.0)), b.in(random_vec<T>(n, seed + 1)),
                                       b.in(random_vec<T>(n, seed + 2)), out, mean, rstd));
          Outputs o{b.result("out", out, n, sum_tol<T>())};
          if (ns) {
            o.push_back(b.result("mean", mean, ns, sum_tol<T>()));
            o.push_back(b.result("rstd", rstd, ns, sum_tol<T>()));
          }
          return o;
        });
}

template <class T>
void modulate_backward_case(Table& t, const std::vector<int64_t>& len, int64_t C, const ModulateDesc& d,
                            unsigned seed) {
  t.add("modulate", {"modulate_backward"}, describe(d) + ", every subset of gh ggamma gbeta " + tname<T>(),
        "C " + std::to_string(C) + " lengths " + join(len), false, [len, C, d, seed](Backend& b) {
          const int64_t count = static_cast<int64_t>(len.size()), n = C * total_of(len);
          const int64_t ns = stats_size(d, count);
          const auto h = random_vec<T>(n, seed, -2.0, 3.0), g = random_vec<T>(n, seed + 1);
          // The statistics the backward reads: given ones, or the CPU forward's saved ones.
          std::vector<T> mean = random_vec<T>(ns, seed + 3), rstd = random_vec<T>(ns, seed + 4, 0.5, 2.0);
          if (!d.use_given_stats && ns) {
            const Seg host_s(len);
            std::vector<T> out(n);
            const auto beta = random_vec<T>(n, seed + 2);
            modulate_forward<T>(d, host_s.view(), h.data(), g.data(), beta.data(), out.data(), mean.data(),
                                rstd.data());
          }
          const kern::Segments s = b.segments(len);
          const T *dh = b.in(h), *dg = b.in(g), *dgout = b.in(random_vec<T>(n, seed + 5));
          const T *dmean = b.in(mean), *drstd = b.in(rstd);
          Outputs o;
          // Every subset of {gh, ggamma, gbeta}, the others null: a skipped output keeps its poison.
          for (int mask = 1; mask < 8; ++mask) {
            const bool want_h = mask & 1, want_g = mask & 2, want_b = mask & 4;
            T *gh = b.out<T>(n), *gg = b.out<T>(n), *gb = b.out<T>(n);
            SB_ON(b, modulate_backward<T>(d, s, dh, dg, dgout, dmean, drstd, want_h ? gh : nullptr,
                                          want_g ? gg : nullptr, want_b ? gb : nullptr));
            const std::string sub = " (asked:" + std::string(want_h ? " gh" : "") + (want_g ? " ggamma" : "") +
                                    (want_b ? " gbeta" : "") + ")";
            const std::pair<const char*, T*> outs[] = {{"gh", gh}, {"ggamma", gg}, {"gbeta", gb}};
            const bool wanted[] = {want_h, want_g, want_b};
            for (int k = 0; k < 3; ++k) {
              Output r = b.result(outs[k].first + sub, outs[k].second, n, sum_tol<T>());
              if (!wanted[k]) r = untouched(std::move(r));
              o.push_back(std::move(r));
            }
          }
          return o;
        });
}

template <class T>
void modulate_cases(Table& t) {
  unsigned seed = std::is_same<T, double>::value ? 100 : 300;
  for (const auto& len : kModulateTables) {
    for (const ModulateDesc& d : sb::test::modulate_descs(6)) modulate_forward_case<T>(t, len, 6, d, seed++, true);
    for (const ModulateDesc& d : sb::test::modulate_descs(5)) modulate_backward_case<T>(t, len, 5, d, seed++);
  }
  for (const ModulateDesc& d : sb::test::modulate_descs(1)) modulate_forward_case<T>(t, {2, 1, 9}, 1, d, seed++, true);
  for (const ModulateDesc& d : sb::test::modulate_descs(4))
    if (d.norm != NormKind::None && !d.use_given_stats)
      modulate_forward_case<T>(t, {3, 17, 64, 1}, 4, d, seed++, false);
}

// ---- pad --------------------------------------------------------------------------------------------

template <class T>
void pad_cases(Table& t) {
  for (int64_t pad = 0; pad <= 3; ++pad) {
    // Ragged with segments at the minimum length pad + 1 (a frame mirrored from both sides), a single
    // one, a long one, and no channels at all.
    const std::vector<std::pair<std::vector<int64_t>, int64_t>> shapes = {
        {{pad + 1, 17, 64, pad + 2}, 5}, {{pad + 1}, 3}, {{300}, 2}, {{pad + 1, 9}, 0}};
    for (const auto& [len, C] : shapes)
      t.add("pad", {"reflect_pad_forward", "reflect_pad_adjoint"},
            "reflect pad " + std::to_string(pad) + " " + tname<T>(), "C " + std::to_string(C) + " lengths " + join(len),
            false, [len = len, C = C, pad](Backend& b) {
              const int64_t count = static_cast<int64_t>(len.size());
              const int64_t ni = C * total_of(len), np = C * (total_of(len) + 2 * pad * count);
              const kern::Segments s = b.segments(len);
              T *y = b.out<T>(np), *gx = b.out<T>(ni);
              SB_ON(b, reflect_pad_forward<T>(C, s, pad, b.in(random_vec<T>(ni, 400 + pad)), y));
              SB_ON(b, reflect_pad_adjoint<T>(C, s, pad, b.in(random_vec<T>(np, 401 + pad)), gx));
              // The adjoint adds up to three padded frames in the CPU's order: held to the sum bound.
              return Outputs{b.result("y", y, np, 0.0), b.result("gx", gx, ni, sum_tol<T>())};
            });
  }
}

// ---- random -----------------------------------------------------------------------------------------

constexpr uint64_t kSeed = 0x0123456789abcdefull, kStream = 7;

template <class T>
void random_cases(Table& t) {
  const int64_t far = (int64_t(1) << 33) - 7;  // crosses 2^32 within the draw
  for (int64_t offset : {int64_t(12345), int64_t(0), far})
    for (int64_t n : {int64_t(0), int64_t(1), int64_t(1000003)})
      t.add("random", {"random_uniform"}, "uniform " + tname<T>(),
            "n " + std::to_string(n) + " offset " + std::to_string(offset), true, [n, offset](Backend& b) {
              T* out = b.out<T>(n);
              SB_ON_HD(b, random_uniform<T>(out, n, kSeed, kStream, b.in(std::vector<int64_t>{offset})));
              return Outputs{b.result("draw", out, n, 0.0)};
            });
  for (int64_t offset : {int64_t(12345), far})
    for (int64_t n : {int64_t(0), int64_t(1), int64_t(5), int64_t(1000003)})
      t.add("random", {"random_normal"}, "normal " + tname<T>(),
            "n " + std::to_string(n) + " offset " + std::to_string(offset), true, [n, offset](Backend& b) {
              T* out = b.out<T>(n);
              SB_ON_HD(b, random_normal<T>(out, n, kSeed, kStream, b.in(std::vector<int64_t>{offset})));
              Output o = b.result("draw", out, n, 0.0);
              // The device's log/sqrt/cos in double, rounded once to T.
              if (std::is_same<T, double>::value) {
                o.tol = 1e-15;
                o.elem_tol = 4e-15;
              } else {
                o.tol = 1e-6;
                o.ulps = 1;
              }
              return Outputs{o};
            });
  // The counter offset is read from memory at launch: moved in place between two draws, the second draw
  // moves on with it.
  t.add("random", {"random_uniform"}, "uniform offset moved in memory " + tname<T>(), "n 4099 offset 12345 then 16444",
        true, [](Backend& b) {
          const int64_t n = 4099;
          int64_t* off = b.in(std::vector<int64_t>{12345});
          T *a = b.out<T>(n), *c = b.out<T>(n);
          SB_ON_HD(b, random_uniform<T>(a, n, kSeed, kStream, off));
          b.write(off, std::vector<int64_t>{12345 + n});
          SB_ON_HD(b, random_uniform<T>(c, n, kSeed, kStream, off));
          return Outputs{b.result("first draw", a, n, 0.0), b.result("draw after the move", c, n, 0.0)};
        });
}

void counter_cases(Table& t) {
  // add_to_counter is CUDA only (the CPU adds in ops::advance_offset): the reference is its definition.
  t.add("random", {"add_to_counter"}, "add_to_counter int64", "adds 7, 1000003, 0 to 5", false, [](Backend& b) {
    int64_t* off = b.in(std::vector<int64_t>{5});
    Outputs o;
    for (int64_t n : {int64_t(7), int64_t(1000003), int64_t(0)}) {
      if (b.cuda())
        gpu::add_to_counter(off, n);
      else
        *off += n;
      o.push_back(b.result("counter after adding " + std::to_string(n), off, 1, 0.0));
    }
    return o;
  });
}

// ---- reduce -----------------------------------------------------------------------------------------

template <class T>
void reduce_cases(Table& t) {
  struct RowsCase {
    int64_t rows, n;
  };
  // n = 1; short rows (one thread per row); one row of one chunk past the short rows (its tail not a
  // multiple of 4) and many such rows; exactly one chunk; just over one chunk (partials, then their sum);
  // long rows; many rows whose chunks share tiles across row ends; 293 chunks, more than one block's
  // staging of partials; no rows.
  const std::vector<RowsCase> rows_cases = {{7, 1},    {1000, 3}, {1, 33},    {1, 1021},   {700, 130}, {5, 1024},
                                            {4, 1025}, {3, 5000}, {37, 2051}, {2, 300000}, {0, 5}};
  for (const RowsCase& c : rows_cases) {
    const std::string shape = "rows " + std::to_string(c.rows) + " x n " + std::to_string(c.n);
    t.add("reduce", {"sum_rows", "norm_rows"}, "sum_rows and norm_rows " + tname<T>(), shape, false, [c](Backend& b) {
      const T* x = b.in(random_vec<T>(c.rows * c.n, 101 + c.n));
      T *s = b.out<T>(c.rows), *nr = b.out<T>(c.rows), *work = b.out<T>(static_cast<size_t>(row_sum_work(c.rows, c.n)));
      SB_ON(b, sum_rows<T>(c.rows, c.n, x, s, work));
      SB_ON(b, norm_rows<T>(c.rows, c.n, x, nr, work));
      return Outputs{b.result("sum", s, c.rows, sum_tol<T>()), b.result("norm", nr, c.rows, sum_tol<T>())};
    });
    t.add("reduce", {"sum_rows_weighted"}, "sum_rows_weighted " + tname<T>(), shape, false, [c](Backend& b) {
      const T *x = b.in(nonzero<T>(c.rows * c.n, 111 + c.n)), *w = b.in(nonzero<T>(c.rows * c.n, 121 + c.n));
      T *s = b.out<T>(c.rows), *work = b.out<T>(static_cast<size_t>(row_sum_work(c.rows, c.n)));
      SB_ON(b, sum_rows_weighted<T>(c.rows, c.n, x, w, s, work));
      return Outputs{b.result("weighted sum", s, c.rows, sum_tol<T>())};
    });
    t.add("reduce", {"max_rows"}, "max_rows with ties, first maximum wins " + tname<T>(), shape, false,
          [c](Backend& b) {
            std::vector<T> x = random_vec<T>(c.rows * c.n, 201 + c.n);
            // Ties at the maximum (above the random range): row r holds 2 at three positions, the first wins.
            // Positions differ per row and fall in one thread's share and across threads.
            for (int64_t r = 0; r < c.rows && c.n >= 3; ++r) {
              const int64_t first = (r * 7) % (c.n / 3 + 1);
              for (int64_t p : {first, first + 256 < c.n ? first + 256 : c.n - 1, c.n - 1}) x[r * c.n + p] = T(2);
            }
            const T* dx = b.in(x);
            T *y = b.out<T>(c.rows), *y2 = b.out<T>(c.rows);
            int64_t* arg = b.out<int64_t>(c.rows);
            SB_ON(b, max_rows<T>(c.rows, c.n, dx, y, arg));
            SB_ON(b, max_rows<T>(c.rows, c.n, dx, y2, static_cast<int64_t*>(nullptr)));
            return Outputs{b.result("max", y, c.rows, 0.0), b.result("argmax", arg, c.rows, 0.0),
                           same_as(b.result("max without argmax", y2, c.rows, 0.0), "max")};
          });
  }
  for (int64_t n : {int64_t(10), int64_t(5000)})  // one thread per row, one block per row
    t.add("reduce", {"max_rows"}, "max_rows, the first NaN of a row wins " + tname<T>(),
          "rows 3 x n " + std::to_string(n), false, [n](Backend& b) {
            const int64_t rows = 3;
            const T nan = std::numeric_limits<T>::quiet_NaN();
            std::vector<T> x = random_vec<T>(rows * n, 301);
            x[3] = nan;  // row 0: NaNs at 3 and n - 1 (3 wins), a larger number at 5
            x[n - 1] = nan;
            x[5] = T(5);
            x[2 * n - 1] = nan;  // row 1: only the last element
            T* y = b.out<T>(rows);
            int64_t* arg = b.out<int64_t>(rows);
            SB_ON(b, max_rows<T>(rows, n, b.in(x), y, arg));
            return Outputs{b.result("max", y, rows, 0.0), b.result("argmax", arg, rows, 0.0)};
          });
  struct ScanCase {
    int64_t outer, n, inner;
  };
  for (const ScanCase& c :
       {ScanCase{3, 257, 5}, ScanCase{1, 10007, 1}, ScanCase{4, 1, 3}, ScanCase{1, 2, 10007}, ScanCase{2, 0, 3}})
    for (bool reverse : {false, true})
      t.add("reduce", {"cumsum"}, std::string(reverse ? "cumsum reverse " : "cumsum ") + tname<T>(),
            "outer " + std::to_string(c.outer) + " n " + std::to_string(c.n) + " inner " + std::to_string(c.inner),
            false, [c, reverse](Backend& b) {
              const int64_t total = c.outer * c.n * c.inner;
              T* y = b.out<T>(total);
              SB_ON(b, cumsum<T>(c.outer, c.n, c.inner, reverse, b.in(random_vec<T>(total, 401 + c.n)), y));
              return Outputs{b.result("y", y, total, sum_tol<T>())};
            });
}

// ---- resample ---------------------------------------------------------------------------------------

template <class T>
void resample_cases(Table& t) {
  struct ResampleCase {
    std::vector<int64_t> in, out;
    int64_t C;
  };
  const std::vector<ResampleCase> cases = {
      {{3, 17, 64, 1}, {6, 34, 128, 5}, 5},  // up
      {{3, 17, 64, 1}, {2, 8, 31, 1}, 5},    // down
      {{3, 17, 64, 1}, {7, 9, 64, 1}, 5},    // mixed, including an identity segment
      {{40}, {97}, 3},
      {{513}, {40}, 2},
      {{1, 2}, {5, 1}, 2},  // single-frame input and output
      {{4, 6}, {8, 3}, 0},  // no channels
  };
  for (const ResampleCase& c : cases)
    t.add("resample", {"resample_linear_forward", "resample_linear_adjoint"}, "resample_linear " + tname<T>(),
          "C " + std::to_string(c.C) + " lengths " + join(c.in) + " to " + join(c.out), false, [c](Backend& b) {
            const int64_t ni = c.C * total_of(c.in), no = c.C * total_of(c.out);
            const kern::Segments in = b.segments(c.in), out = b.segments(c.out);
            T *y = b.out<T>(no), *gx = b.out<T>(ni);
            SB_ON(b, resample_linear_forward<T>(c.C, in, out, b.in(random_vec<T>(ni, 300)), y));
            SB_ON(b, resample_linear_adjoint<T>(c.C, in, out, b.in(random_vec<T>(no, 301)), gx));
            return Outputs{b.result("y", y, no, sum_tol<T>()), b.result("gx", gx, ni, sum_tol<T>())};
          });
}

// ---- segment_reduce ---------------------------------------------------------------------------------

template <class T>
void segment_reduce_cases(Table& t) {
  for (const auto& len : std::vector<std::vector<int64_t>>{{3, 17, 64, 1}, {40}, {300, 5, 513}, {4, 0, 6, 0}, {1}})
    for (bool per_segment : {true, false})
      for (int64_t C : {int64_t(6), int64_t(0)}) {
        if (C == 0 && len.size() != 4) continue;  // one channel-free case
        t.add("segment_reduce", {"segment_channel_sum", "segment_channel_broadcast"},
              std::string(per_segment ? "per segment " : "in total ") + tname<T>(),
              "C " + std::to_string(C) + " lengths " + join(len), false, [len, per_segment, C](Backend& b) {
                const int64_t count = static_cast<int64_t>(len.size()), n = C * total_of(len);
                const int64_t ny = per_segment ? count * C : C;
                const kern::Segments s = b.segments(len);
                T *y = b.out<T>(ny), *xb = b.out<T>(n);
                SB_ON(b, segment_channel_sum<T>(C, s, per_segment, b.in(random_vec<T>(n, 500)), y));
                SB_ON(b, segment_channel_broadcast<T>(C, s, per_segment, b.in(random_vec<T>(ny, 507)), xb));
                return Outputs{b.result("sum", y, ny, sum_tol<T>()), b.result("broadcast", xb, n, 0.0)};
              });
      }
  // The mix: two products and a sum per element, uncontracted on both sides, so bit-identical (tol 0).
  for (const auto& len : std::vector<std::vector<int64_t>>{{3, 17, 64, 1}, {40}, {300, 5, 513}, {4, 0, 6, 0}})
    for (bool shared : {false, true})
      t.add("segment_reduce", {"segment_mix"},
            std::string(shared ? "mix, one alpha " : "mix, alpha per segment ") + tname<T>(),
            "C 6 lengths " + join(len), false, [len, shared](Backend& b) {
              const int64_t C = 6, count = static_cast<int64_t>(len.size()), n = C * total_of(len);
              const kern::Segments s = b.segments(len);
              T* out = b.out<T>(n);
              SB_ON(b, segment_mix<T>(C, s, shared, b.in(nonzero<T>(n, 510)), b.in(nonzero<T>(n, 511)),
                                      b.in(nonzero<T>(shared ? 1 : count, 512, 0.05, 0.95)), out));
              return Outputs{b.result("mix", out, n, 0.0)};
            });
}

// ---- skeleton_conv ----------------------------------------------------------------------------------

constexpr double kSlope = 0.2;

std::vector<Topology> conv_topologies() {
  return {
      make_topology("sparse7 k5", 8, 5, 7, 5, sparse7()),
      make_topology("sparse7 k3", 8, 5, 7, 3, sparse7()),
      make_topology("sparse7 k1", 8, 5, 7, 1, sparse7()),
      make_topology("dense 1x1 k5", 1, 6, 13, 5, {{0}}),
      make_topology("critic head 261 to 1", 1, 1, 261, 5, {{0}}),
      make_topology("mixamo29 9x9 k5", 29, 9, 9, 5, mixamo29()),
      // Few channels per entity (2 and 3: one row per thread) and many (33) in one direction with 2 in the
      // other.
      make_topology("sparse7 2x3 k5", 8, 2, 3, 5, sparse7()),
      make_topology("sparse7 3x2 k3", 8, 3, 2, 3, sparse7()),
      make_topology("dense 33x2 k5", 1, 33, 2, 5, {{0}}),
  };
}

// A leaky layer's output for the adjoints' act argument: non-zero values of both signs with every 7th an
// exact 0 (phi'(0) is the slope: only a positive value is active).
template <class T>
std::vector<T> activation(size_t n, unsigned seed) {
  std::vector<T> a = nonzero<T>(n, seed);
  for (size_t k = 0; k < a.size(); k += 7) a[k] = T(0);
  return a;
}

// The weight-gradient entries outside the mask (+0 exactly on every backend).
template <class T>
std::vector<T> outside_mask(const Topology& t, const std::vector<T>& gw) {
  std::vector<T> v;
  for (int64_t o = 0; o < t.cout(); ++o)
    for (int64_t i = 0; i < t.cin(); ++i)
      if (!t.in_mask(o, i))
        for (int64_t m = 0; m < t.ksize; ++m) v.push_back(gw[static_cast<size_t>((o * t.cin() + i) * t.ksize + m)]);
  return v;
}

template <class T>
void skeleton_conv_cases(Table& t) {
  for (const Topology& topo : conv_topologies()) {
    std::vector<std::vector<int64_t>> lengths = {{3, 17, 64}, {700}};
    if (topo.ksize == 1) lengths.push_back({1, 4, 9});
    for (const auto& lens : lengths) {
      const std::string shape = topo.name + " (Cout " + std::to_string(topo.cout()) + ", Cin " +
                                std::to_string(topo.cin()) + ") lengths " + join(lens);
      const size_t nx = static_cast<size_t>(topo.cin() * total_of(lens)),
                   ny = static_cast<size_t>(topo.cout() * total_of(lens));
      const size_t nw = static_cast<size_t>(topo.nw());
      for (int variant = 0; variant < 4; ++variant) {
        const bool bias = variant % 2 == 0, act = variant >= 2;
        t.add(
            "skeleton_conv", {"skeleton_conv_forward"},
            std::string("forward") + (bias ? " with bias" : " no bias") + (act ? " leaky epilogue " : " ") + tname<T>(),
            shape, false, [topo, lens, nx, ny, nw, bias, act](Backend& b) {
              const kern::SkelConvGeom g = b.geometry(topo);
              const kern::Segments s = b.segments(lens);
              T* y = b.out<T>(ny);
              SB_ON(b, skeleton_conv_forward<T>(g, s, b.in(nonzero<T>(nx, 1)), b.in(nonzero<T>(nw, 2)),
                                                bias ? b.in(nonzero<T>(topo.cout(), 3)) : nullptr, y, act, T(kSlope)));
              return Outputs{b.result("y", y, ny, sum_tol<T>())};
            });
      }
      // The adjoints plain and reading gy through the leaky epilogue's derivative (act: some zeros, which
      // take the slope).
      for (const bool masked : {false, true}) {
        const std::string through = masked ? " through the leaky derivative " : " ";
        t.add("skeleton_conv", {"skeleton_conv_backward_data"},
              "backward data (reflect-adjoint gather)" + through + tname<T>(), shape, false,
              [topo, lens, nx, ny, nw, masked](Backend& b) {
                const kern::SkelConvGeom g = b.geometry(topo);
                const kern::Segments s = b.segments(lens);
                T* gx = b.out<T>(nx);
                const T* act = masked ? b.in(activation<T>(ny, 13)) : nullptr;
                SB_ON(b, skeleton_conv_backward_data<T>(g, s, b.in(nonzero<T>(ny, 4)), act, T(kSlope),
                                                        b.in(nonzero<T>(nw, 5)), gx));
                return Outputs{b.result("gx", gx, nx, sum_tol<T>())};
              });
        t.add("skeleton_conv", {"skeleton_conv_backward_weight"}, "backward weight and bias" + through + tname<T>(),
              shape, false, [topo, lens, nx, ny, nw, masked](Backend& b) {
                const kern::SkelConvGeom g = b.geometry(topo);
                const kern::Segments s = b.segments(lens);
                const T *x = b.in(nonzero<T>(nx, 6)), *gy = b.in(nonzero<T>(ny, 7));
                const T* act = masked ? b.in(activation<T>(ny, 14)) : nullptr;
                T *gw = b.out<T>(nw), *gb = b.out<T>(topo.cout()), *gw2 = b.out<T>(nw);
                SB_ON(b, skeleton_conv_backward_weight<T>(g, s, x, gy, act, T(kSlope), gw, gb));
                // Without gb the weight part is the same bits.
                SB_ON(b, skeleton_conv_backward_weight<T>(g, s, x, gy, act, T(kSlope), gw2, static_cast<T*>(nullptr)));
                const std::vector<T> gwh = b.read(gw, nw);
                return Outputs{Backend::result_of("gw", gwh, sum_tol<T>()),
                               Backend::result_of("gw outside the mask (+0 exactly)", outside_mask(topo, gwh), 0.0),
                               b.result("gb", gb, topo.cout(), sum_tol<T>()),
                               same_as(b.result("gw without gb", gw2, nw, sum_tol<T>()), "gw")};
              });
      }
      t.add("skeleton_conv", {"skeleton_conv_double_backward"},
            "double backward (accumulated gw, eps_out) " + tname<T>(), shape, false,
            [topo, lens, nx, ny, nw](Backend& b) {
              const kern::SkelConvGeom g = b.geometry(topo);
              const kern::Segments s = b.segments(lens);
              const T *eps = b.in(nonzero<T>(nx, 8)), *delta = b.in(nonzero<T>(ny, 9)), *w = b.in(nonzero<T>(nw, 10));
              auto u = nonzero<T>(ny, 11);
              for (size_t k = 0; k < u.size(); k += 7) u[k] = T(0);  // phi'(0) is the slope (u > 0 is active)
              const auto gw0 = nonzero<T>(nw, 12);  // accumulated into: the same start on every backend
              T *gw = b.in(gw0), *eps_out = b.out<T>(ny), *gw_last = b.in(gw0);
              SB_ON(b, skeleton_conv_double_backward<T>(g, s, eps, delta, nullptr, w, b.in(u), T(kSlope), true, nullptr,
                                                        gw, eps_out));
              // The last layer: no eps_out, no u; the weight part is the same bits.
              SB_ON(b, skeleton_conv_double_backward<T>(g, s, eps, delta, nullptr, w, nullptr, T(kSlope), true, nullptr,
                                                        gw_last, nullptr));
              // delta read through phi'(u), as the penalty's forward leaves it.
              T* gw_act = b.in(gw0);
              SB_ON(b, skeleton_conv_double_backward<T>(g, s, eps, delta, b.in(u), w, b.in(u), T(kSlope), true, nullptr,
                                                        gw_act, nullptr));
              return Outputs{b.result("gw", gw, nw, sum_tol<T>()), b.result("eps_out", eps_out, ny, sum_tol<T>()),
                             same_as(b.result("gw of the last layer", gw_last, nw, sum_tol<T>()), "gw"),
                             b.result("gw with delta through phi'(u)", gw_act, nw, sum_tol<T>())};
            });
      // The penalty's fused backward: gw overwritten (poisoned start, so every entry must be written) and
      // scaled by a scalar read on the device; the entries outside the mask are 0 * scale exactly.
      t.add("skeleton_conv", {"skeleton_conv_double_backward"},
            "double backward (overwritten gw scaled on the device) " + tname<T>(), shape, false,
            [topo, lens, nx, ny, nw](Backend& b) {
              const kern::SkelConvGeom g = b.geometry(topo);
              const kern::Segments s = b.segments(lens);
              const T *eps = b.in(nonzero<T>(nx, 15)), *delta = b.in(nonzero<T>(ny, 16)), *w = b.in(nonzero<T>(nw, 17));
              auto u = nonzero<T>(ny, 18);
              for (size_t k = 0; k < u.size(); k += 7) u[k] = T(0);
              const T* scale = b.in(std::vector<T>{T(-1.75)});
              T *gw = b.out<T>(nw), *eps_out = b.out<T>(ny), *gw_plain = b.out<T>(nw);
              SB_ON(b, skeleton_conv_double_backward<T>(g, s, eps, delta, b.in(u), w, b.in(u), T(kSlope), false, scale,
                                                        gw, eps_out));
              SB_ON(b, skeleton_conv_double_backward<T>(g, s, eps, delta, b.in(u), w, nullptr, T(kSlope), false,
                                                        nullptr, gw_plain, nullptr));
              const std::vector<T> gwh = b.read(gw, nw);
              return Outputs{Backend::result_of("gw scaled", gwh, sum_tol<T>()),
                             Backend::result_of("gw outside the mask (-0 exactly)", outside_mask(topo, gwh), 0.0),
                             b.result("eps_out", eps_out, ny, sum_tol<T>()),
                             b.result("gw unscaled", gw_plain, nw, sum_tol<T>())};
            });
    }
  }
}

}  // namespace

std::vector<Case> parity_table() {
  Table t;
  adam_cases<double>(t);
  adam_cases<float>(t);
  contact_loss_cases<double>(t);
  contact_loss_cases<float>(t);

  adam_multi_cases<double>(t);
  adam_multi_cases<float>(t);
  elementwise_cases<double>(t);
  elementwise_cases<float>(t);
  elementwise_all_type_cases<double>(t);
  elementwise_all_type_cases<float>(t);
  elementwise_all_type_cases<int64_t>(t);
  gradient_penalty_cases<double>(t);
  gradient_penalty_cases<float>(t);
  index_linalg_cases<double>(t);
  index_linalg_cases<float>(t);
  modulate_cases<double>(t);
  modulate_cases<float>(t);
  pad_cases<double>(t);
  pad_cases<float>(t);
  random_cases<double>(t);
  random_cases<float>(t);
  counter_cases(t);
  reduce_cases<double>(t);
  reduce_cases<float>(t);
  resample_cases<double>(t);
  resample_cases<float>(t);
  segment_reduce_cases<double>(t);
  segment_reduce_cases<float>(t);
  skeleton_conv_cases<double>(t);
  skeleton_conv_cases<float>(t);
  return std::move(t.cases);
}

#define SB_PARITY_LISTED(T, types, ret, name, op, params) v.push_back(family + "/" #name);
#define SB_PARITY_FAMILY(fam, LIST) \
  family = fam;                     \
  LIST(SB_PARITY_LISTED, T)

std::vector<std::string> listed_kernels() {
  std::vector<std::string> v;
  std::string family;
  SB_PARITY_FAMILY("adam", SB_ADAM_KERNELS)
  SB_PARITY_FAMILY("contact_loss", SB_CONTACT_LOSS_KERNELS)
  SB_PARITY_FAMILY("elementwise", SB_ELEMENTWISE_KERNELS)
  SB_PARITY_FAMILY("gradient_penalty", SB_GRADIENT_PENALTY_KERNELS)
  SB_PARITY_FAMILY("index_linalg", SB_INDEX_LINALG_KERNELS)
  SB_PARITY_FAMILY("modulate", SB_MODULATE_KERNELS)
  SB_PARITY_FAMILY("pad", SB_PAD_KERNELS)
  SB_PARITY_FAMILY("random", SB_RANDOM_KERNELS)
  SB_PARITY_FAMILY("reduce", SB_REDUCE_KERNELS)
  SB_PARITY_FAMILY("resample", SB_RESAMPLE_KERNELS)
  SB_PARITY_FAMILY("segment_reduce", SB_SEGMENT_REDUCE_KERNELS)
  SB_PARITY_FAMILY("skeleton_conv", SB_SKELETON_CONV_KERNELS)
  return v;
}

}  // namespace sb::test::parity
