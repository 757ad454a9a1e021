// The names the CUDA kernel parity tests (tests/cuda/test_cuda_<family>.cpp) share, in one namespace so
// a test file says `using namespace sb::test::parity;` instead of repeating a list of using-declarations:
// the device helpers of tests/support/cuda.h, the host helpers of tests/support/kernel_test.h, the
// poisoned output Out<T> and the stated tolerance tol<T>() (float64 1e-12, float32 1e-5).
#pragma once
#include "support/cuda.h"
#include "support/kernel_test.h"

namespace sb::test::parity {

using sb::test::DeviceBuffer;
using sb::test::DeviceSegments;
using sb::test::random_vec;
using sb::test::same_bits;
using sb::test::total_of;
using sb::test::type_name;

template <class T>
using Out = sb::test::PoisonedOut<T>;

template <class T>
constexpr double tol() {
  return sb::test::parity_tol<T>();
}

}  // namespace sb::test::parity
