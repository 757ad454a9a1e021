// Helpers for the GPU tests (the parity table tests/parity/parity_table.cpp and tests/cuda, tag [cuda]):
// a skip when there is no GPU (CPU-only builds and GPU-less machines such as CI), device buffers, and the
// relative error used by the stated tolerances. On the GPU machine bench/cuda_run.sh sets SKELBLEND_REQUIRE_GPU=1,
// which turns the skip into a failure, so a parity run can never pass by skipping.
#pragma once
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <string>
#include <type_traits>
#include <vector>

#include "kernels/cuda_backend.h"
#include "kernels/segments.h"

namespace sb::test {

inline bool gpu_required() {
  const char* v = std::getenv("SKELBLEND_REQUIRE_GPU");
  return v && std::string(v) == "1";
}

// In a [cuda] test: returns from the test (with a warning) when no GPU is usable.
#define SB_REQUIRE_CUDA()                                                                           \
  do {                                                                                              \
    if (!::sb::cuda::available()) {                                                                 \
      if (::sb::test::gpu_required()) FAIL("SKELBLEND_REQUIRE_GPU=1 but no CUDA device is usable"); \
      WARN("skipped: no CUDA device (a CPU-only build or a machine without a GPU)");                \
      return;                                                                                       \
    }                                                                                               \
  } while (0)

// A device array of n T's, filled from / read back into host vectors.
template <class T>
class DeviceBuffer {
 public:
  explicit DeviceBuffer(size_t n) : n_(n), p_(n ? static_cast<T*>(cuda::device_malloc(n * sizeof(T))) : nullptr) {}
  explicit DeviceBuffer(const std::vector<T>& host) : DeviceBuffer(host.size()) { upload(host); }
  ~DeviceBuffer() { cuda::device_free(p_); }
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  void upload(const std::vector<T>& host) {
    REQUIRE(host.size() == n_);
    if (n_) cuda::copy(p_, host.data(), n_ * sizeof(T), cuda::CopyKind::HostToDevice);
  }
  std::vector<T> download() const {
    std::vector<T> h(n_);
    if (n_) cuda::copy(h.data(), p_, n_ * sizeof(T), cuda::CopyKind::DeviceToHost);
    return h;
  }
  // Fills with a poison value (NaN for floats), so an element a kernel fails to write shows.
  void poison() {
    std::vector<T> h(n_, poison_value());
    upload(h);
  }
  T* get() const { return p_; }
  size_t size() const { return n_; }

 private:
  static T poison_value() {
    if constexpr (std::is_floating_point<T>::value)
      return std::nan("");
    else
      return static_cast<T>(-7777777);
  }
  size_t n_;
  T* p_;
};

// A ragged table with device copies of len and start, as the CUDA kernels expect (kernels/kernel_list.h).
struct DeviceSegments {
  std::vector<int64_t> len, start;
  DeviceBuffer<int64_t> d_len, d_start;
  explicit DeviceSegments(const std::vector<int64_t>& l) : len(l), start(prefix(l)), d_len(len), d_start(start) {}
  kern::Segments view() const {
    int64_t total = 0;
    for (auto v : len) total += v;
    kern::Segments s{static_cast<int64_t>(len.size()), len.data(), start.data(), total};
    s.d_len = d_len.get();
    s.d_start = d_start.get();
    return s;
  }
  // The host-only view, for the CPU reference kernel.
  kern::Segments host_view() const {
    kern::Segments s = view();
    s.d_len = s.d_start = nullptr;
    return s;
  }

 private:
  static std::vector<int64_t> prefix(const std::vector<int64_t>& l) {
    std::vector<int64_t> s(l.size(), 0);
    for (size_t k = 1; k < l.size(); ++k) s[k] = s[k - 1] + l[k - 1];
    return s;
  }
};

// The parity tolerance of a sum-like kernel (relative, norm-wise): float64 1e-12, float32 1e-5.
template <class T>
constexpr double parity_tol() {
  return std::is_same<T, double>::value ? 1e-12 : 1e-5;
}
inline int64_t total_of(const std::vector<int64_t>& len) {
  int64_t t = 0;
  for (auto v : len) t += v;
  return t;
}

// ||a - b|| / max(||b||, tiny), NaN-propagating (a NaN anywhere gives NaN, which fails every bound).
template <class A, class B>
double rel_error(const std::vector<A>& a, const std::vector<B>& b) {
  REQUIRE(a.size() == b.size());
  double num = 0, den = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = static_cast<double>(a[i]) - static_cast<double>(b[i]);
    if (!std::isfinite(static_cast<double>(a[i])) || !std::isfinite(static_cast<double>(b[i]))) return std::nan("");
    num += d * d;
    den += static_cast<double>(b[i]) * static_cast<double>(b[i]);
  }
  return std::sqrt(num) / std::max(std::sqrt(den), 1e-300);
}

// Requires rel_error(gpu, cpu) <= tol (and finite), printing the error either way.
#define SB_REQUIRE_PARITY(gpu, cpu, tol)                                  \
  do {                                                                    \
    const double sb_rel_ = ::sb::test::rel_error((gpu), (cpu));           \
    INFO("relative error " << sb_rel_ << " (tolerance " << (tol) << ")"); \
    REQUIRE(std::isfinite(sb_rel_));                                      \
    REQUIRE(sb_rel_ <= (tol));                                            \
  } while (0)

}  // namespace sb::test
