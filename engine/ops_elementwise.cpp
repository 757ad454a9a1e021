// Elementwise ops and their backward formulas (engine/ops.h). Backwards use only ops, and recompute
// what they need from the inputs (never from a saved output, which would tie the output to its own
// graph node); constants such as leaky_relu's slope mask carry no gradient since their derivative is 0.
#include <algorithm>

#include "engine/op_support.h"
#include "kernels/elementwise.h"

namespace sb::ops {

using detail::check_same;
using detail::dispatch_float;

namespace {

Shape broadcast_shapes(const char* op, const Shape& a, const Shape& b) {
  const size_t n = std::max(a.size(), b.size());
  Shape out(n);
  for (size_t i = 0; i < n; ++i) {
    const int64_t da = i < n - a.size() ? 1 : a[i - (n - a.size())];
    const int64_t db = i < n - b.size() ? 1 : b[i - (n - b.size())];
    SB_CHECK(da == db || da == 1 || db == 1, "[{}] shapes {} and {} do not broadcast", op, shape_str(a), shape_str(b));
    out[i] = da == 1 ? db : da;
  }
  return out;
}

// Strides of t read as if broadcast to `shape` (0 on broadcast dimensions).
Shape broadcast_strides(const Tensor& t, const Shape& shape) {
  Shape st(shape.size(), 0);
  const size_t off = shape.size() - t.shape().size();
  for (size_t i = 0; i < t.shape().size(); ++i) st[off + i] = t.shape()[i] == 1 ? 0 : t.strides()[i];
  return st;
}

Tensor binary_kernel(const char* op, kern::BinaryOp k, const Tensor& a, const Tensor& b) {
  check_same(op, a, b);
  Shape shape = broadcast_shapes(op, a.shape(), b.shape());
  Tensor out = empty(shape, a.dtype(), a.device());
  Shape sa = broadcast_strides(a, shape), sb_ = broadcast_strides(b, shape);
  dispatch_float(op, a.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(a.device(), binary<T>)
    (k, static_cast<int>(shape.size()), shape.data(), a.data<T>(), sa.data(), b.data<T>(), sb_.data(), out.data<T>());
  });
  return out;
}

Tensor unary_kernel(const char* op, kern::UnaryOp k, const Tensor& x, double p = 0.0) {
  Tensor xc = x.contiguous();
  Tensor out = empty(x.shape(), x.dtype(), x.device());
  dispatch_float(op, x.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(x.device(), unary<T>)(k, x.numel(), xc.data<T>(), out.data<T>(), p);
  });
  return out;
}

}  // namespace

Tensor add(const Tensor& a, const Tensor& b) {
  Tensor out = binary_kernel("add", kern::BinaryOp::Add, a, b);
  Shape sa = a.shape(), sb_ = b.shape();
  return record("add", out, {a, b}, [sa, sb_](const Tensor& g) -> std::vector<Tensor> {
    return {sum_to(g, sa), sum_to(g, sb_)};
  });
}

Tensor sub(const Tensor& a, const Tensor& b) {
  Tensor out = binary_kernel("sub", kern::BinaryOp::Sub, a, b);
  Shape sa = a.shape(), sb_ = b.shape();
  return record("sub", out, {a, b}, [sa, sb_](const Tensor& g) -> std::vector<Tensor> {
    return {sum_to(g, sa), sum_to(neg(g), sb_)};
  });
}

Tensor mul(const Tensor& a, const Tensor& b) {
  Tensor out = binary_kernel("mul", kern::BinaryOp::Mul, a, b);
  return record("mul", out, {a, b}, [a, b](const Tensor& g) -> std::vector<Tensor> {
    Tensor ga = a.requires_grad() ? sum_to(mul(g, b), a.shape()) : Tensor();
    Tensor gb = b.requires_grad() ? sum_to(mul(g, a), b.shape()) : Tensor();
    return {ga, gb};
  });
}

Tensor div(const Tensor& a, const Tensor& b) {
  Tensor out = binary_kernel("div", kern::BinaryOp::Div, a, b);
  return record("div", out, {a, b}, [a, b](const Tensor& g) -> std::vector<Tensor> {
    Tensor ga = a.requires_grad() ? sum_to(div(g, b), a.shape()) : Tensor();
    Tensor gb = b.requires_grad() ? sum_to(neg(div(mul(g, a), mul(b, b))), b.shape()) : Tensor();
    return {ga, gb};
  });
}

Tensor add(const Tensor& a, double s) {
  Tensor out = unary_kernel("add_scalar", kern::UnaryOp::AddScalar, a, s);
  return record("add_scalar", out, {a}, [](const Tensor& g) -> std::vector<Tensor> { return {g}; });
}

Tensor mul(const Tensor& a, double s) {
  Tensor out = unary_kernel("mul_scalar", kern::UnaryOp::MulScalar, a, s);
  return record("mul_scalar", out, {a}, [s](const Tensor& g) -> std::vector<Tensor> { return {mul(g, s)}; });
}

Tensor rsub(double s, const Tensor& a) {
  Tensor out = unary_kernel("rsub_scalar", kern::UnaryOp::RsubScalar, a, s);
  return record("rsub_scalar", out, {a}, [](const Tensor& g) -> std::vector<Tensor> { return {neg(g)}; });
}

Tensor neg(const Tensor& x) {
  Tensor out = unary_kernel("neg", kern::UnaryOp::Neg, x);
  return record("neg", out, {x}, [](const Tensor& g) -> std::vector<Tensor> { return {neg(g)}; });
}

Tensor abs(const Tensor& x) {
  Tensor out = unary_kernel("abs", kern::UnaryOp::Abs, x);
  return record("abs", out, {x}, [x](const Tensor& g) -> std::vector<Tensor> { return {mul(g, sign(x))}; });
}

Tensor exp(const Tensor& x) {
  Tensor out = unary_kernel("exp", kern::UnaryOp::Exp, x);
  return record("exp", out, {x}, [x](const Tensor& g) -> std::vector<Tensor> { return {mul(g, exp(x))}; });
}

Tensor log(const Tensor& x) {
  Tensor out = unary_kernel("log", kern::UnaryOp::Log, x);
  return record("log", out, {x}, [x](const Tensor& g) -> std::vector<Tensor> { return {div(g, x)}; });
}

Tensor sqrt(const Tensor& x) {
  Tensor out = unary_kernel("sqrt", kern::UnaryOp::Sqrt, x);
  return record("sqrt", out, {x}, [x](const Tensor& g) -> std::vector<Tensor> { return {div(mul(g, 0.5), sqrt(x))}; });
}

Tensor square(const Tensor& x) {
  Tensor out = unary_kernel("square", kern::UnaryOp::Square, x);
  return record("square", out, {x}, [x](const Tensor& g) -> std::vector<Tensor> { return {mul(g, mul(x, 2.0))}; });
}

Tensor pow(const Tensor& x, double p) {
  Tensor out = unary_kernel("pow", kern::UnaryOp::PowScalar, x, p);
  return record("pow", out, {x}, [x, p](const Tensor& g) -> std::vector<Tensor> {
    if (p == 1.0) return {g};
    return {mul(g, mul(pow(x, p - 1.0), p))};
  });
}

Tensor sigmoid(const Tensor& x) {
  Tensor out = unary_kernel("sigmoid", kern::UnaryOp::Sigmoid, x);
  return record("sigmoid", out, {x}, [x](const Tensor& g) -> std::vector<Tensor> {
    Tensor s = sigmoid(x);
    return {mul(g, mul(s, rsub(1.0, s)))};
  });
}

Tensor tanh(const Tensor& x) {
  Tensor out = unary_kernel("tanh", kern::UnaryOp::Tanh, x);
  return record("tanh", out, {x}, [x](const Tensor& g) -> std::vector<Tensor> {
    Tensor t = tanh(x);
    return {mul(g, rsub(1.0, square(t)))};
  });
}

Tensor leaky_relu(const Tensor& x, double slope) {
  Tensor out = unary_kernel("leaky_relu", kern::UnaryOp::LeakyRelu, x, slope);
  return record("leaky_relu", out, {x},
                [x, slope](const Tensor& g) -> std::vector<Tensor> { return {mul(g, leaky_mask(x, slope))}; });
}

Tensor clamp_min(const Tensor& x, double lo) {
  Tensor out = unary_kernel("clamp_min", kern::UnaryOp::ClampMin, x, lo);
  return record("clamp_min", out, {x},
                [x, lo](const Tensor& g) -> std::vector<Tensor> { return {mul(g, step_gt(x, lo))}; });
}

Tensor reciprocal_or_zero(const Tensor& x) {
  Tensor out = unary_kernel("reciprocal_or_zero", kern::UnaryOp::ReciprocalOrZero, x);
  return record("reciprocal_or_zero", out, {x},
                [x](const Tensor& g) -> std::vector<Tensor> { return {neg(mul(g, square(reciprocal_or_zero(x))))}; });
}

Tensor where(const Tensor& mask, const Tensor& a, const Tensor& b) {
  check_same("where", a, b);
  check_same("where", mask, a);
  Shape shape = broadcast_shapes("where", broadcast_shapes("where", mask.shape(), a.shape()), b.shape());
  Tensor out = empty(shape, a.dtype(), a.device());
  Shape sm = broadcast_strides(mask, shape), sa = broadcast_strides(a, shape), sb_ = broadcast_strides(b, shape);
  dispatch_float("where", a.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(a.device(), where<T>)
    (static_cast<int>(shape.size()), shape.data(), mask.data<T>(), sm.data(), a.data<T>(), sa.data(), b.data<T>(),
     sb_.data(), out.data<T>());
  });
  Tensor m = mask.detach();
  return record("where", out, {Tensor(), a, b}, [m, a, b](const Tensor& g) -> std::vector<Tensor> {
    Tensor z = zeros({}, g.dtype(), g.device());
    Tensor ga = a.requires_grad() ? sum_to(where(m, g, z), a.shape()) : Tensor();
    Tensor gb = b.requires_grad() ? sum_to(where(m, z, g), b.shape()) : Tensor();
    return {Tensor(), ga, gb};
  });
}

Tensor step_gt(const Tensor& x, double threshold) {
  Tensor out = unary_kernel("step_gt", kern::UnaryOp::StepGt, x, threshold);
  return out;
}
Tensor leaky_mask(const Tensor& x, double slope) {
  return unary_kernel("leaky_mask", kern::UnaryOp::LeakyMask, x, slope);
}
Tensor sign(const Tensor& x) { return unary_kernel("sign", kern::UnaryOp::Sign, x); }

}  // namespace sb::ops
