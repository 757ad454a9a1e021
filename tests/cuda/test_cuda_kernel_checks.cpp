// The host-side checks of the CUDA twins, which the parity table (tests/parity/parity_table.cpp) cannot
// see because the CPU kernels take host tables and no device copies: a twin given a table or geometry
// without its device copies, a bad transposed list, segments too short for the padding, missing given
// statistics, a negative count, a null offset, (Adam's multi-tensor update) element runs and a chunk
// table that does not fit, or a row sum over several chunks without its workspace is refused before any
// launch, with a message naming its op. Tag [cuda]: skipped without a GPU, a failure under SKELBLEND_REQUIRE_GPU=1.
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "base/check.h"
#include "kernels/adam.h"
#include "kernels/modulate.h"
#include "kernels/pad.h"
#include "kernels/random.h"
#include "kernels/reduce.h"
#include "kernels/resample.h"
#include "kernels/skeleton_conv.h"
#include "parity/generators.h"
#include "support/cuda.h"

using namespace sb::kern;
using sb::test::DeviceBuffer;
using sb::test::DeviceSegments;

TEST_CASE("cuda modulate: host-side checks name the op", "[cuda]") {
  SB_REQUIRE_CUDA();
  const DeviceSegments s({3, 2});
  DeviceBuffer<double> x(2 * 5);
  ModulateDesc d;
  d.channels = 2;
  d.norm = NormKind::Instance;
  // A table without its device copies is refused before any launch.
  CHECK_THROWS_WITH(
      gpu::modulate_forward<double>(d, s.host_view(), x.get(), x.get(), x.get(), x.get(), nullptr, nullptr),
      Catch::Contains("[modulate]") && Catch::Contains("d_len"));
  d.use_given_stats = true;
  CHECK_THROWS_WITH(gpu::modulate_forward<double>(d, s.view(), x.get(), x.get(), x.get(), x.get(), nullptr, nullptr),
                    Catch::Contains("[modulate] expected given mean and rstd"));
}

TEST_CASE("cuda reflect_pad and resample_linear: host-side checks name the op", "[cuda]") {
  SB_REQUIRE_CUDA();
  const DeviceSegments s({3, 2}), t({3});
  DeviceBuffer<double> x(2 * 5), y(2 * 13);
  CHECK_THROWS_WITH(gpu::reflect_pad_forward<double>(2, s.view(), 2, x.get(), y.get()),
                    Catch::Contains("[reflect_pad]") && Catch::Contains("pad + 1"));
  CHECK_THROWS_WITH(gpu::resample_linear_forward<double>(2, s.view(), t.view(), x.get(), y.get()),
                    Catch::Contains("[resample_linear]"));
}

TEST_CASE("cuda random: n = 0 is a no-op, a negative n and a null offset name the op", "[cuda]") {
  SB_REQUIRE_CUDA();
  constexpr uint64_t kSeed = 0x0123456789abcdefull, kStream = 7;
  const DeviceBuffer<int64_t> doff(std::vector<int64_t>{0});
  gpu::random_uniform<float>(nullptr, 0, kSeed, kStream, doff.get());
  gpu::random_normal<double>(nullptr, 0, kSeed, kStream, doff.get());
  DeviceBuffer<float> out(4);
  CHECK_THROWS_WITH(gpu::random_uniform<float>(out.get(), -1, kSeed, kStream, doff.get()),
                    Catch::Contains("[random_uniform]"));
  CHECK_THROWS_WITH(gpu::random_normal<float>(out.get(), 4, kSeed, kStream, nullptr),
                    Catch::Contains("[random_normal]"));
}

TEST_CASE("cuda skeleton_conv: host-side checks reject missing device lists, a bad transpose and short segments",
          "[cuda]") {
  SB_REQUIRE_CUDA();
  const sb::test::parity::Topology t =
      sb::test::parity::make_topology("chain3", 3, 2, 3, 5, {{0, 1}, {0, 1, 2}, {1, 2}});
  DeviceBuffer<int32_t> ptr(t.ptr), idx(t.idx), rptr(t.rptr), ridx(t.ridx);
  SkelConvGeom dev = t.host();
  dev.d_nbr_ptr = ptr.get();
  dev.d_nbr_idx = idx.get();
  dev.d_rev_ptr = rptr.get();
  dev.d_rev_idx = ridx.get();
  DeviceSegments ds({3, 7});
  const int64_t total = 10;
  DeviceBuffer<double> x(static_cast<size_t>(t.cin() * total)), w(static_cast<size_t>(t.nw())),
      y(static_cast<size_t>(t.cout() * total));
  auto message_of = [&](const SkelConvGeom& g, const Segments& s, bool data) {
    try {
      if (data)
        gpu::skeleton_conv_backward_data<double>(g, s, y.get(), nullptr, 0.0, w.get(), x.get());
      else
        gpu::skeleton_conv_forward<double>(g, s, x.get(), w.get(), nullptr, y.get(), false, 0.2);
    } catch (const sb::Error& e) {
      return e.message();
    }
    return std::string("no error");
  };
  CHECK(message_of(dev, ds.view(), false) == "no error");
  CHECK(message_of(dev, ds.view(), true) == "no error");
  SkelConvGeom no_dev = dev;
  no_dev.d_nbr_ptr = nullptr;
  CHECK(
      message_of(no_dev, ds.view(), false).rfind("[skeleton_conv] expected device copies of the neighbour lists", 0) ==
      0);
  SkelConvGeom no_rev = dev;
  no_rev.d_rev_idx = nullptr;
  CHECK(
      message_of(no_rev, ds.view(), true).rfind("[skeleton_conv] expected device copies of the transposed lists", 0) ==
      0);
  std::vector<int32_t> bad_ridx = t.ridx;
  std::swap(bad_ridx[0], bad_ridx[1]);  // input entity 0's readers out of order
  SkelConvGeom bad_rev = dev;
  bad_rev.rev_idx = bad_ridx.data();
  CHECK(message_of(bad_rev, ds.view(), true)
            .rfind("[skeleton_conv] expected rev_idx to be the transpose of nbr_idx", 0) == 0);
  CHECK(
      message_of(dev, ds.host_view(), false).rfind("[skeleton_conv] expected device copies of the segment table", 0) ==
      0);
  DeviceSegments short_segs({3, 2});
  const std::string short_msg = message_of(dev, short_segs.view(), false);
  CHECK(short_msg.rfind("[skeleton_conv] expected segments of at least 3 frames", 0) == 0);
  CHECK(short_msg.find("got 2 frames in segment 1") != std::string::npos);
}

TEST_CASE("cuda adam_update_multi: host-side checks refuse element runs, missing device tables and bad chunks",
          "[cuda]") {
  SB_REQUIRE_CUDA();
  DeviceBuffer<float> p(5), m(5), v(5), g(5);
  DeviceBuffer<int64_t> step(std::vector<int64_t>{1});
  AdamSlot<float> s;
  s.p = p.get();
  s.m = m.get();
  s.v = v.get();
  s.n = 5;
  std::vector<AdamSlot<float>> slots{s};
  std::vector<int64_t> cs(2);
  adam_chunk_starts<float>(1, slots.data(), cs.data());
  DeviceBuffer<AdamSlot<float>> d_slots(slots);
  DeviceBuffer<int64_t> d_cs(cs);
  AdamTable<float> t;
  t.count = 1;
  t.slots = slots.data();
  t.chunk_start = cs.data();
  t.d_slots = d_slots.get();
  t.d_chunk_start = d_cs.get();
  const float* grads[1] = {g.get()};
  const AdamHyper h;
  CHECK_NOTHROW(gpu::adam_update_multi<float>(t, grads, nullptr, step.get(), h));
  AdamTable<float> no_dev = t;
  no_dev.d_slots = nullptr;
  CHECK_THROWS_WITH(gpu::adam_update_multi<float>(no_dev, grads, nullptr, step.get(), h),
                    Catch::StartsWith("[adam_update_multi] expected host and device tables"));
  const std::vector<int64_t> runs{0, 2};
  slots[0].nruns = 1;
  slots[0].runs = runs.data();
  CHECK_THROWS_WITH(gpu::adam_update_multi<float>(t, grads, nullptr, step.get(), h),
                    Catch::Contains("element runs are a CPU form"));
  slots[0].nruns = 0;
  slots[0].runs = nullptr;
  cs[1] = 2;  // claims two chunks for five elements
  CHECK_THROWS_WITH(gpu::adam_update_multi<float>(t, grads, nullptr, step.get(), h),
                    Catch::Contains("chunk_start does not cover"));
}

TEST_CASE("cuda row sums: rows longer than a chunk need their workspace", "[cuda]") {
  SB_REQUIRE_CUDA();
  const int64_t n = 3 * kSumChunk + 5;
  DeviceBuffer<float> x(std::vector<float>(static_cast<size_t>(2 * n), 1.0f)), y(2),
      work(static_cast<size_t>(row_sum_work(2, n)));
  CHECK_THROWS_WITH(gpu::sum_rows<float>(2, n, x.get(), y.get(), nullptr),
                    Catch::StartsWith("[sum_rows] 2 rows of 3077: expected a workspace of 8 partials"));
  CHECK_THROWS_WITH(gpu::norm_rows<float>(2, n, x.get(), y.get(), nullptr), Catch::StartsWith("[norm_rows]"));
  CHECK_NOTHROW(gpu::sum_rows<float>(2, n, x.get(), y.get(), work.get()));
  CHECK_NOTHROW(gpu::sum_rows<float>(2, kSumChunk, x.get(), y.get(), nullptr));  // one chunk: no partials
}
