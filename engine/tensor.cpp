// Tensor storage, views' metadata, factories and host access (engine/tensor.h).
#include "engine/tensor.h"

#include <cstring>

#include "engine/allocator.h"
#include "engine/autograd.h"
#include "engine/ops.h"
#include "kernels/cuda_backend.h"
#include "kernels/elementwise.h"

namespace sb {

Storage::Storage(size_t b, Device d) : bytes(b), device(d) { data = pool_allocate(d, b); }
Storage::~Storage() { pool_release(device, data, bytes); }

int64_t shape_numel(const Shape& s) {
  int64_t n = 1;
  for (auto v : s) n *= v;
  return n;
}

Shape contiguous_strides(const Shape& s) {
  Shape st(s.size());
  int64_t acc = 1;
  for (int64_t d = static_cast<int64_t>(s.size()) - 1; d >= 0; --d) {
    st[d] = acc;
    acc *= s[d];
  }
  return st;
}

std::string shape_str(const Shape& s) { return fmt::format("[{}]", fmt::join(s, ", ")); }

int64_t Tensor::size(int64_t d) const {
  const int64_t n = dim();
  if (d < 0) d += n;
  SB_CHECK(d >= 0 && d < n, "[tensor] dimension {} out of range for a {}-d tensor", d, n);
  return shape()[d];
}

int64_t Tensor::numel() const { return shape_numel(shape()); }

bool Tensor::is_contiguous() const {
  int64_t acc = 1;
  for (int64_t d = dim() - 1; d >= 0; --d) {
    if (shape()[d] != 1 && strides()[d] != acc) return false;
    acc *= shape()[d];
  }
  return true;
}

std::string Tensor::describe() const {
  if (!defined()) return "undefined";
  return fmt::format("{}{} {}", dtype_name(dtype()), shape_str(shape()), device_name(device()));
}

template <class T>
T* Tensor::data() const {
  SB_CHECK(dtype() == dtype_of<T>::value, "[tensor] expected {}, got {}", dtype_name(dtype_of<T>::value), describe());
  return static_cast<T*>(impl().storage->data) + impl().offset;
}
template float* Tensor::data<float>() const;
template double* Tensor::data<double>() const;
template int64_t* Tensor::data<int64_t>() const;

void* Tensor::raw_data() const {
  return static_cast<char*>(impl().storage->data) + impl().offset * dtype_size(dtype());
}

Tensor& Tensor::set_requires_grad(bool r) {
  SB_CHECK(is_leaf(), "[autograd] requires_grad can only be set on a leaf tensor");
  SB_CHECK(!r || dtype() != DType::I64, "[autograd] an int64 tensor cannot require gradients");
  impl().requires_grad = r;
  return *this;
}

Tensor Tensor::grad() const { return impl().grad ? Tensor(impl().grad) : Tensor(); }
void Tensor::zero_grad() const { impl().grad.reset(); }
void Tensor::set_grad(const Tensor& g) const { impl().grad = g.defined() ? g.impl_ptr() : nullptr; }

Tensor Tensor::detach() const {
  auto t = std::make_shared<TensorImpl>();
  t->storage = impl().storage;
  t->offset = impl().offset;
  t->shape = impl().shape;
  t->strides = impl().strides;
  t->dtype = impl().dtype;
  t->device = impl().device;
  return Tensor(t);
}

void Tensor::backward(const Tensor& grad_output, bool create_graph) const {
  sb::backward({*this}, {grad_output}, create_graph);
}

template <class T>
std::vector<T> Tensor::to_std() const {
  Tensor c = contiguous();
  if (c.device() != Device::CPU) c = c.to(Device::CPU);
  std::vector<T> out(static_cast<size_t>(c.numel()));
  if (out.empty()) return out;  // no memcpy with the null data() of an empty vector
  if (c.dtype() == dtype_of<T>::value) {
    std::memcpy(out.data(), c.raw_data(), out.size() * sizeof(T));
  } else if (c.dtype() == DType::F32) {
    const float* p = c.data<float>();
    for (size_t i = 0; i < out.size(); ++i) out[i] = static_cast<T>(p[i]);
  } else if (c.dtype() == DType::F64) {
    const double* p = c.data<double>();
    for (size_t i = 0; i < out.size(); ++i) out[i] = static_cast<T>(p[i]);
  } else {
    const int64_t* p = c.data<int64_t>();
    for (size_t i = 0; i < out.size(); ++i) out[i] = static_cast<T>(p[i]);
  }
  return out;
}
template std::vector<float> Tensor::to_std<float>() const;
template std::vector<double> Tensor::to_std<double>() const;
template std::vector<int64_t> Tensor::to_std<int64_t>() const;

std::vector<double> Tensor::to_vector() const { return to_std<double>(); }

double Tensor::item() const {
  SB_CHECK(numel() == 1, "[item] expected a one-element tensor, got {}", describe());
  return to_vector()[0];
}

Tensor Tensor::to(Device d) const {
  if (d == device()) return *this;
  Tensor out = empty(shape(), dtype(), d);
  out.copy_(*this);
  // Not recorded by autograd: a parameter moved to the GPU is a new leaf (set_requires_grad again).
  return out;
}

Tensor Tensor::to(DType d) const { return ops::cast(*this, d); }
Tensor Tensor::contiguous() const { return is_contiguous() ? *this : ops::contiguous(*this); }
Tensor Tensor::clone() const { return ops::contiguous(*this, /*force_copy=*/true); }

void Tensor::copy_(const Tensor& src) const {
  SB_CHECK(src.shape() == shape(), "[copy_] expected {}, got {}", describe(), src.describe());
  SB_CHECK(src.dtype() == dtype() && is_contiguous(),
           "[copy_] expected a contiguous destination of the source's dtype, got {} <- {}", describe(), src.describe());
  Tensor s = src.contiguous();
  if (device() == Device::CUDA || s.device() == Device::CUDA) {  // any direction, host <-> device included
    if (numel() == 0) return;
    const cuda::CopyKind k = s.device() == device()     ? cuda::CopyKind::DeviceToDevice
                             : device() == Device::CUDA ? cuda::CopyKind::HostToDevice
                                                        : cuda::CopyKind::DeviceToHost;
    cuda::copy(raw_data(), s.raw_data(), numel() * dtype_size(dtype()), k);
    return;
  }
  if (numel() > 0) std::memmove(raw_data(), s.raw_data(), numel() * dtype_size(dtype()));
}

void Tensor::fill_(double v) const {
  SB_CHECK(is_contiguous(), "[fill_] expected a contiguous tensor, got {}", describe());
  const int64_t n = numel();
  if (device() == Device::CUDA) {
    if (n == 0) return;
    if (dtype() == DType::F32)
      kern::gpu::fill(n, data<float>(), v);
    else if (dtype() == DType::F64)
      kern::gpu::fill(n, data<double>(), v);
    else
      kern::gpu::fill(n, data<int64_t>(), v);
    return;
  }
  if (dtype() == DType::F32) {
    float* p = data<float>();
    for (int64_t i = 0; i < n; ++i) p[i] = static_cast<float>(v);
  } else if (dtype() == DType::F64) {
    double* p = data<double>();
    for (int64_t i = 0; i < n; ++i) p[i] = v;
  } else {
    int64_t* p = data<int64_t>();
    for (int64_t i = 0; i < n; ++i) p[i] = static_cast<int64_t>(v);
  }
}

Tensor empty(const Shape& shape, DType dtype, Device device) {
  for (auto s : shape) SB_CHECK(s >= 0, "[tensor] negative dimension in shape {}", shape_str(shape));
  auto t = std::make_shared<TensorImpl>();
  const int64_t n = shape_numel(shape);
  t->storage = std::make_shared<Storage>(static_cast<size_t>(n) * dtype_size(dtype), device);
  t->shape = shape;
  t->strides = contiguous_strides(shape);
  t->dtype = dtype;
  t->device = device;
  return Tensor(t);
}

Tensor full(const Shape& shape, double value, DType dtype, Device device) {
  Tensor t = empty(shape, dtype, device);
  t.fill_(value);
  return t;
}
Tensor zeros(const Shape& shape, DType dtype, Device device) { return full(shape, 0.0, dtype, device); }
Tensor ones(const Shape& shape, DType dtype, Device device) { return full(shape, 1.0, dtype, device); }
Tensor zeros_like(const Tensor& t) { return zeros(t.shape(), t.dtype(), t.device()); }
Tensor scalar_tensor(double v, DType dtype) { return full({}, v, dtype); }

Tensor from_vector(const std::vector<double>& values, const Shape& shape, DType dtype) {
  SB_CHECK(static_cast<int64_t>(values.size()) == shape_numel(shape), "[from_vector] expected {} values for {}, got {}",
           shape_numel(shape), shape_str(shape), values.size());
  Tensor t = empty(shape, dtype);
  if (dtype == DType::F32) {
    float* p = t.data<float>();
    for (size_t i = 0; i < values.size(); ++i) p[i] = static_cast<float>(values[i]);
  } else if (dtype == DType::F64) {
    if (!values.empty()) std::memcpy(t.data<double>(), values.data(), values.size() * sizeof(double));
  } else {
    int64_t* p = t.data<int64_t>();
    for (size_t i = 0; i < values.size(); ++i) p[i] = static_cast<int64_t>(values[i]);
  }
  return t;
}

Tensor from_indices(const std::vector<int64_t>& values, const Shape& shape) {
  Shape s = shape.empty() ? Shape{static_cast<int64_t>(values.size())} : shape;
  SB_CHECK(static_cast<int64_t>(values.size()) == shape_numel(s), "[from_indices] expected {} values, got {}",
           shape_numel(s), values.size());
  Tensor t = empty(s, DType::I64);
  if (!values.empty()) std::memcpy(t.data<int64_t>(), values.data(), values.size() * sizeof(int64_t));
  return t;
}

}  // namespace sb
