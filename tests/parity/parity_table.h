// The kernel parity table: every kernel of every family (kernels/<family>.h, listed by kernels/kernel_list.h)
// appears in it with its input generator, its shapes (empty, one-element, odd, non-contiguous and
// ragged cases where the kernel takes them) and a stated tolerance. A case runs on a Backend and returns
// its outputs; tests/parity/test_parity.cpp runs each case on the CPU kernels (the reference) and on
//   - the CUDA twins (tag [cuda]; a GPU machine), twice, for parity and for identical bits on a repeat;
//   - for the kernels whose element function is host/device (kernels/elementwise_formulas.h,
//     kernels/philox_core.h, kernels/adam_formula.h), that function mapped one element at a time on the
//     host exactly as the CUDA kernel maps it (Impl::Host, untagged: every CPU build checks most of the
//     formulas the card runs).
// The table itself is tests/parity/parity_table.cpp; its generators are tests/parity/generators.h.
#pragma once
#include <algorithm>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "kernels/segments.h"
#include "kernels/skeleton_conv.h"
#include "parity/generators.h"
#include "support/cuda.h"

namespace sb::test::parity {

// Where a case runs: the CPU kernels (kern::), their CUDA twins (kern::gpu::), or the host/device element
// functions mapped on the host as the CUDA kernels map them (host twins, tests/parity/host_twins.h).
enum class Impl { Cpu, Cuda, Host };
const char* impl_name(Impl i);

// One output of a case, as doubles (float and int64 values convert exactly, so equal doubles are equal
// bits, signed zeros included).
struct Output {
  std::string name;
  std::vector<double> values;
  bool is_float = false;  // float32 values (the one-ulp bound applies to them)
  // The stated tolerance: relative, norm-wise (||got - cpu|| / ||cpu||); 0 means bit-identical, NaNs at the
  // same places included.
  double tol = 0;
  double elem_tol = -1;    // >= 0: also |got_i - cpu_i| <= elem_tol |cpu_i| for every element
  int ulps = -1;           // >= 0: also every float element within this many ulps (float32 only)
  std::string same_as;     // non-empty: bit-identical to that output of the same run (same backend)
  bool untouched = false;  // a buffer the kernel was told to skip: it must still hold the poison
};

// The memory a case's kernels read and write on one Impl: host vectors on the CPU and the host twins,
// device buffers on CUDA. Outputs start poisoned (NaN, or -7777777 for integers), so an element a
// kernel fails to write fails the comparison.
class Backend {
 public:
  explicit Backend(Impl impl) : impl_(impl) {}
  Impl impl() const { return impl_; }
  bool cuda() const { return impl_ == Impl::Cuda; }

  // A copy of host on this backend (null when empty).
  template <class T>
  T* in(const std::vector<T>& host) {
    if (host.empty()) return nullptr;
    if (cuda()) {
      auto buf = std::make_shared<DeviceBuffer<T>>(host);
      keep_.push_back(buf);
      return buf->get();
    }
    auto v = std::make_shared<std::vector<T>>(host);
    keep_.push_back(v);
    return v->data();
  }
  // A poisoned output of n elements.
  template <class T>
  T* out(size_t n) {
    return in(std::vector<T>(n, poison<T>()));
  }
  template <class T>
  std::vector<T> read(const T* p, size_t n) const {
    std::vector<T> h(n);
    if (n == 0) return h;
    if (cuda())
      cuda::copy(h.data(), p, n * sizeof(T), cuda::CopyKind::DeviceToHost);
    else
      std::copy(p, p + n, h.begin());
    return h;
  }
  template <class T>
  void write(T* p, const std::vector<T>& h) const {
    if (h.empty()) return;
    if (cuda())
      cuda::copy(p, h.data(), h.size() * sizeof(T), cuda::CopyKind::HostToDevice);
    else
      std::copy(h.begin(), h.end(), p);
  }
  // A segment table of these lengths (device copies on CUDA, as the CUDA kernels expect).
  kern::Segments segments(const std::vector<int64_t>& len);
  // The geometry of a topology (host lists always; device copies of all four lists on CUDA).
  kern::SkelConvGeom geometry(const Topology& t);

  // An output read back from p (n elements), with the case's tolerance.
  template <class T>
  Output result(std::string name, const T* p, size_t n, double tol) const {
    return result_of(std::move(name), read(p, n), tol);
  }
  template <class T>
  static Output result_of(std::string name, const std::vector<T>& v, double tol) {
    Output o;
    o.name = std::move(name);
    o.values.assign(v.begin(), v.end());
    o.is_float = std::is_same<T, float>::value;
    o.tol = tol;
    return o;
  }

  template <class T>
  static T poison() {
    if constexpr (std::is_floating_point<T>::value)
      return std::numeric_limits<T>::quiet_NaN();
    else
      return static_cast<T>(-7777777);
  }

 private:
  Impl impl_;
  std::vector<std::shared_ptr<void>> keep_;
};

using Outputs = std::vector<Output>;

struct Case {
  std::string family;                // kernels/<family>.h
  std::vector<std::string> kernels;  // the kernels of the family's list it calls
  std::string name;                  // variant and element type
  std::string shape;                 // the sizes, as the failure message prints them
  bool host = false;                 // runs on Impl::Host too (a host/device element function)
  std::function<Outputs(Backend&)> run;
};

// The whole table, in family order.
std::vector<Case> parity_table();

// Every kernel of every family list, as "family/kernel" (from the lists of kernels/kernel_list.h).
std::vector<std::string> listed_kernels();

}  // namespace sb::test::parity
