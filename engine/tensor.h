// Tensor: an N-d strided view of a reference-counted storage block, with a dtype (float32, float64,
// int64), a device tag (CPU, CUDA) and autograd metadata. Views (reshape, permute, slice, expand) share
// storage; ops produce fresh contiguous tensors. Ownership: Tensor is a shared handle; storage returns to
// the pooled allocator when the last view goes.
#pragma once
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "base/check.h"
#include "engine/dtype.h"

namespace sb {

using Shape = std::vector<int64_t>;
struct Node;

struct Storage {
  Storage(size_t bytes, Device device);
  ~Storage();
  Storage(const Storage&) = delete;
  Storage& operator=(const Storage&) = delete;
  void* data = nullptr;
  size_t bytes = 0;
  Device device = Device::CPU;
};

struct TensorImpl {
  std::shared_ptr<Storage> storage;
  int64_t offset = 0;  // in elements
  Shape shape, strides;
  DType dtype = DType::F32;
  Device device = Device::CPU;
  // autograd
  bool requires_grad = false;        // leaves: set by the user; results: set when a grad_fn is attached
  std::shared_ptr<Node> grad_fn;     // null for leaves
  std::shared_ptr<TensorImpl> grad;  // accumulated by backward() on leaves
};

class Tensor {
 public:
  Tensor() = default;
  explicit Tensor(std::shared_ptr<TensorImpl> impl) : impl_(std::move(impl)) {}

  bool defined() const { return impl_ != nullptr; }
  const Shape& shape() const { return impl().shape; }
  const Shape& strides() const { return impl().strides; }
  int64_t dim() const { return static_cast<int64_t>(impl().shape.size()); }
  int64_t size(int64_t d) const;  // negative d counts from the end
  int64_t numel() const;
  int64_t offset() const { return impl().offset; }
  DType dtype() const { return impl().dtype; }
  Device device() const { return impl().device; }
  bool is_contiguous() const;
  std::string describe() const;  // "float32[2, 3] cpu"

  // Element pointer (offset applied). Checks the dtype.
  template <class T>
  T* data() const;
  void* raw_data() const;

  // Autograd.
  bool requires_grad() const { return impl().requires_grad; }
  Tensor& set_requires_grad(bool r = true);
  bool is_leaf() const { return impl().grad_fn == nullptr; }
  const std::shared_ptr<Node>& grad_fn() const { return impl().grad_fn; }
  Tensor grad() const;  // undefined when none accumulated
  void zero_grad() const;
  void set_grad(const Tensor& g) const;
  Tensor detach() const;  // same storage, no history
  void backward(const Tensor& grad_output = Tensor(), bool create_graph = false) const;

  // Host access (for tests, I/O and logging; never inside an op, see docs/architecture.md).
  double item() const;
  std::vector<double> to_vector() const;
  template <class T>
  std::vector<T> to_std() const;

  // Conversions (differentiable where it makes sense: to(dtype) between float types is).
  Tensor to(DType d) const;
  Tensor to(Device d) const;
  Tensor contiguous() const;
  Tensor clone() const;

  // In-place writes (optimizers, initialisers; never recorded by autograd).
  void copy_(const Tensor& src) const;
  void fill_(double v) const;

  TensorImpl& impl() const {
    SB_CHECK(impl_ != nullptr, "[tensor] use of an undefined tensor");
    return *impl_;
  }
  const std::shared_ptr<TensorImpl>& impl_ptr() const { return impl_; }

 private:
  std::shared_ptr<TensorImpl> impl_;
};

// Factories.
Tensor empty(const Shape& shape, DType dtype = DType::F32, Device device = Device::CPU);
Tensor zeros(const Shape& shape, DType dtype = DType::F32, Device device = Device::CPU);
Tensor ones(const Shape& shape, DType dtype = DType::F32, Device device = Device::CPU);
Tensor full(const Shape& shape, double value, DType dtype = DType::F32, Device device = Device::CPU);
Tensor from_vector(const std::vector<double>& values, const Shape& shape, DType dtype = DType::F32);
Tensor from_indices(const std::vector<int64_t>& values, const Shape& shape = {});
Tensor scalar_tensor(double v, DType dtype = DType::F32);
Tensor zeros_like(const Tensor& t);

int64_t shape_numel(const Shape& s);
Shape contiguous_strides(const Shape& s);
std::string shape_str(const Shape& s);

}  // namespace sb
