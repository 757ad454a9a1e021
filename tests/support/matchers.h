// Catch2 matchers for numeric results. Every matcher also requires all values to be finite, so a NaN
// can never pass a tolerance check by accident.
#pragma once
#include <catch2/catch.hpp>
#include <cmath>
#include <sstream>
#include <vector>

#include "engine/tensor.h"

namespace sb::test {

class AllCloseMatcher : public Catch::MatcherBase<std::vector<double>> {
 public:
  AllCloseMatcher(std::vector<double> expected, double rtol, double atol)
      : expected_(std::move(expected)), rtol_(rtol), atol_(atol) {}
  bool match(const std::vector<double>& actual) const override {
    if (actual.size() != expected_.size()) {
      why_ = "sizes differ";
      return false;
    }
    for (size_t i = 0; i < actual.size(); ++i) {
      if (!std::isfinite(actual[i]) || !std::isfinite(expected_[i])) {
        std::ostringstream os;
        os << "non-finite value at " << i << ": " << actual[i] << " vs " << expected_[i];
        why_ = os.str();
        return false;
      }
      if (std::abs(actual[i] - expected_[i]) > atol_ + rtol_ * std::abs(expected_[i])) {
        std::ostringstream os;
        os.precision(17);
        os << "first mismatch at " << i << ": " << actual[i] << " vs " << expected_[i];
        why_ = os.str();
        return false;
      }
    }
    return true;
  }
  std::string describe() const override {
    std::ostringstream os;
    os << "is close (rtol " << rtol_ << ", atol " << atol_ << ") to the expected " << expected_.size()
       << " finite values; " << why_;
    return os.str();
  }

 private:
  std::vector<double> expected_;
  double rtol_, atol_;
  mutable std::string why_;
};

inline AllCloseMatcher AllClose(std::vector<double> expected, double rtol = 1e-6, double atol = 1e-9) {
  return AllCloseMatcher(std::move(expected), rtol, atol);
}
inline AllCloseMatcher AllClose(const Tensor& expected, double rtol = 1e-6, double atol = 1e-9) {
  return AllCloseMatcher(expected.to_vector(), rtol, atol);
}

// Bitwise equality of two tensors' values (determinism checks).
inline bool same_bits(const Tensor& a, const Tensor& b) {
  if (a.shape() != b.shape() || a.dtype() != b.dtype()) return false;
  Tensor ac = a.contiguous(), bc = b.contiguous();
  return std::memcmp(ac.raw_data(), bc.raw_data(), static_cast<size_t>(a.numel()) * dtype_size(a.dtype())) == 0;
}

}  // namespace sb::test
