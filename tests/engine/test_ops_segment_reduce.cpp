// Per-channel segment sums and their broadcast (engine/ops_segment_reduce.cpp): known answers and
// gradchecks.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

TEST_CASE("segment_channel_sum and broadcast", "[gradcheck]") {
  Segs s = make_segments({3, 2});
  Tensor x = from_vector({1, 2, 3, 4, 5, 6, 10, 20, 30, 40}, {10}, DType::F64);  // C = 2
  CHECK_THAT(ops::segment_channel_sum(x, s, true).to_vector(), AllClose({6, 15, 30, 70}));
  CHECK_THAT(ops::segment_channel_sum(x, s, false).to_vector(), AllClose({36, 85}));
  check_gradients([s](auto& v) { return ops::segment_channel_sum(v[0], s, true); }, {random_tensor({10}, 1)});
  check_gradients([s](auto& v) { return ops::segment_channel_broadcast(v[0], s, false, {10}); },
                  {random_tensor({2}, 2)});
}
