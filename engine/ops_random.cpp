// Random draws from the counter-based Philox generator (engine/ops.h, kernels/random.h). The counter
// offset lives in a tensor so a replayed (captured) step draws fresh numbers without host reads.
#include "engine/op_support.h"
#include "kernels/random.h"

namespace sb::ops {

namespace {
void check_offset(const char* op, const Tensor& offset) {
  SB_CHECK(offset.defined() && offset.dtype() == DType::I64 && offset.numel() == 1,
           "[{}] expected a one-element int64 offset tensor, got {}", op, offset.describe());
}
}  // namespace

Tensor random_normal(const Shape& shape, uint64_t seed, uint64_t stream, const Tensor& offset, DType dtype) {
  check_offset("random_normal", offset);
  Tensor out = empty(shape, dtype, offset.device());
  detail::dispatch_float("random_normal", dtype, [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(offset.device(), random_normal<T>)(out.data<T>(), out.numel(), seed, stream, offset.data<int64_t>());
  });
  return out;
}

Tensor random_uniform(const Shape& shape, uint64_t seed, uint64_t stream, const Tensor& offset, DType dtype) {
  check_offset("random_uniform", offset);
  Tensor out = empty(shape, dtype, offset.device());
  detail::dispatch_float("random_uniform", dtype, [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(offset.device(), random_uniform<T>)(out.data<T>(), out.numel(), seed, stream, offset.data<int64_t>());
  });
  return out;
}

void advance_offset(const Tensor& offset, int64_t n) {
  check_offset("advance_offset", offset);
  if (offset.device() == Device::CUDA)
    kern::gpu::add_to_counter(offset.data<int64_t>(), n);  // stays on the device: no host read or sync
  else
    *offset.data<int64_t>() += n;
}

}  // namespace sb::ops
