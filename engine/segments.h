// Segment tables of ragged batches on the engine side (see kernels/segments.h for the memory layout):
// K motions of unequal length, or the real/fake/interpolated inputs of the critic, in one tensor.
// Ragged ops take a contiguous tensor with channels * total elements; a uniform table with a
// (count, C, L) tensor keeps that 3-d shape, one segment with a (C, L) tensor keeps its 2-d shape, and
// anything else is flat.
#pragma once
#include <memory>
#include <vector>

#include "engine/tensor.h"
#include "kernels/segments.h"

namespace sb {

struct SegmentTable {
  std::vector<int64_t> len, start;  // start = prefix sums of len
  int64_t total = 0;
  kern::Segments view() const { return {static_cast<int64_t>(len.size()), len.data(), start.data(), total}; }
  // The view for kernels of `device`: on CUDA it also points at device copies of len and start, uploaded
  // once per table on first use and freed with it.
  kern::Segments view(Device device) const;
  int64_t count() const { return static_cast<int64_t>(len.size()); }
  bool uniform() const;
  bool operator==(const SegmentTable& o) const { return len == o.len; }

 private:
  mutable std::shared_ptr<void> device_copy_;  // [len | start] on the GPU
};
using Segs = std::shared_ptr<const SegmentTable>;

Segs make_segments(std::vector<int64_t> lengths);
Segs uniform_segments(int64_t count, int64_t length);

// Channels of a ragged tensor (numel / total), checked.
int64_t ragged_channels(const char* op, const Tensor& x, const Segs& s);
// The result shape of a ragged op producing `channels` channels over `s`, following the input's form.
Shape ragged_shape(const Tensor& like, const Segs& s, int64_t channels);

}  // namespace sb
