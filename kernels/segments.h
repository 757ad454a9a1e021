// Ragged batches. Segment k of a ragged tensor with C channels is a contiguous (C x len[k]) block that
// starts at element C * start[k]; start is the prefix sum of len. A uniform batch (B, C, L) is the special
// case len = {L, ..., L}, so one kernel serves both. Kernels never read across a segment boundary.
#pragma once
#include <cstdint>

namespace sb::kern {

struct Segments {
  int64_t count = 0;               // number of segments (motions, or real/fake/interpolated inputs)
  const int64_t* len = nullptr;    // frames per segment, host memory on the CPU backend
  const int64_t* start = nullptr;  // prefix sums of len (start[0] = 0), same memory as len
  int64_t total = 0;               // sum of len
  // Device copies of len and start for the CUDA kernels (kernels/kernel_list.h), which read the table
  // on the device and use the host arrays above only to size their launches. Null on the CPU backend.
  const int64_t* d_len = nullptr;
  const int64_t* d_start = nullptr;
};

}  // namespace sb::kern
