// The CPU-only stand-ins of every CUDA entry point (kernels/cuda/no_cuda.cpp, defined from the lists of
// kernels/kernel_list.h): in a build without nvcc every kernel family's gpu:: twin and every runtime, graph
// and profile entry point marked THROWS throws exactly "[op] has no CUDA build", before touching any
// pointer (they are all null here); the RETURNS entries answer "no device" without throwing. The checks
// are generated from the same lists, so an entry added to a list is checked without editing this file,
// and the counts below prove the lists were walked. In a CUDA build the entry points are real (their
// parity: tests/parity/parity_table.cpp) and this test has nothing to check.
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>
#include <type_traits>

#include "kernels/adam.h"
#include "kernels/contact_loss.h"
#include "kernels/cuda/graph.h"
#include "kernels/cuda/profile.h"
#include "kernels/cuda_backend.h"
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

namespace {

template <class A>
using Value = std::remove_cv_t<std::remove_reference_t<A>>;

// Calls f with a value-initialised argument of every parameter type (null pointers, zero sizes, empty
// tables) and requires the throw naming `op`.
template <class R, class... A>
void expect_no_build(const char* name, const char* op, R (*f)(A...)) {
  INFO("entry " << name);
  CHECK_THROWS_WITH(f(Value<A>{}...), Catch::Equals(std::string("[") + op + "] has no CUDA build"));
}

// Calls f likewise and requires it not to throw (a query or a cleanup call of a build without a device).
template <class R, class... A>
void expect_answer(const char* name, R (*f)(A...)) {
  INFO("entry " << name);
  CHECK_NOTHROW(f(Value<A>{}...));
}

int g_kernels = 0, g_entries = 0;

}  // namespace

#define SB_TEST_KERNEL(T, types, ret, name, op, params) \
  SB_KERNEL_TYPE_##types##_##T(++g_kernels; expect_no_build(#name "<" #T ">", op, &::sb::kern::gpu::name<T>);)
#define SB_TEST_KERNELS(LIST) LIST(SB_TEST_KERNEL, float) LIST(SB_TEST_KERNEL, double) LIST(SB_TEST_KERNEL, int64_t)
#define SB_TEST_ENTRY_THROWS(ns, name, op) expect_no_build(#name, op, &ns::name)
#define SB_TEST_ENTRY_RETURNS(ns, name, op) expect_answer(#name, &ns::name)
#define SB_TEST_ENTRY(ns, how, ret, name, op, params, ...) \
  ++g_entries;                                             \
  SB_TEST_ENTRY_##how(ns, name, op);
#define SB_TEST_RUNTIME_ENTRY(...) SB_TEST_ENTRY(::sb::cuda, __VA_ARGS__)
#define SB_TEST_PROFILE_ENTRY(...) SB_TEST_ENTRY(::sb::cuda::profile, __VA_ARGS__)

TEST_CASE("no_cuda: every CUDA twin and entry point throws 'has no CUDA build' naming its op, in a CPU-only build",
          "[kernels]") {
  if (sb::cuda::compiled()) {
    SUCCEED("CUDA build: the entry points are real (tests/parity/parity_table.cpp)");
    return;
  }
  g_kernels = g_entries = 0;
  SB_TEST_KERNELS(SB_ADAM_KERNELS)
  SB_TEST_KERNELS(SB_CONTACT_LOSS_KERNELS)
  SB_TEST_KERNELS(SB_ELEMENTWISE_KERNELS)
  SB_TEST_KERNELS(SB_GRADIENT_PENALTY_KERNELS)
  SB_TEST_KERNELS(SB_INDEX_LINALG_KERNELS)
  SB_TEST_KERNELS(SB_MODULATE_KERNELS)
  SB_TEST_KERNELS(SB_PAD_KERNELS)
  SB_TEST_KERNELS(SB_RANDOM_KERNELS)
  SB_TEST_KERNELS(SB_REDUCE_KERNELS)
  SB_TEST_KERNELS(SB_RESAMPLE_KERNELS)
  SB_TEST_KERNELS(SB_SEGMENT_REDUCE_KERNELS)
  SB_TEST_KERNELS(SB_SKELETON_CONV_KERNELS)
  SB_CUDA_RUNTIME_ENTRIES(SB_TEST_RUNTIME_ENTRY)
  SB_CUDA_GRAPH_ENTRIES(SB_TEST_RUNTIME_ENTRY)
  SB_CUDA_PROFILE_ENTRIES(SB_TEST_PROFILE_ENTRY)
  // 39 kernels in 79 instantiations (float and double; int64 for ALL, GPU_ALL and GPU_INT64 entries, which
  // GPU_INT64 has alone) and 23 entry points: a list that stops expanding shows here.
  CHECK(g_kernels == 79);
  CHECK(g_entries == 23);
  // The answers of a build without a device.
  CHECK_FALSE(sb::cuda::compiled());
  CHECK_FALSE(sb::cuda::available());
  CHECK(sb::cuda::device_name().empty());
  CHECK(sb::cuda::device_count() == 0);
  CHECK_FALSE(sb::cuda::graph_capturing());
  CHECK(sb::cuda::profile::collect().empty());
  CHECK_FALSE(sb::cuda::profile::g_on);
}

TEST_CASE("no_cuda: profile phase scopes nest and restore the outer phase in every build", "[kernels]") {
  namespace prof = sb::cuda::profile;
  const std::string outer = prof::current_phase();
  {
    prof::ProfilePhase a("test.outer");
    CHECK(std::string(prof::current_phase()) == "test.outer");
    {
      prof::ProfilePhase b("test.inner");
      CHECK(std::string(prof::current_phase()) == "test.inner");
    }
    CHECK(std::string(prof::current_phase()) == "test.outer");
  }
  CHECK(prof::current_phase() == outer);
}
