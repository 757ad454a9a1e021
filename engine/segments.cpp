// Segment tables (engine/segments.h).
#include "engine/segments.h"

#include "kernels/cuda_backend.h"

namespace sb {

kern::Segments SegmentTable::view(Device device) const {
  kern::Segments v = view();
  if (device == Device::CUDA) {
    const size_t n = len.size();
    if (!device_copy_) {
      std::vector<int64_t> host(len);
      host.insert(host.end(), start.begin(), start.end());
      device_copy_ = cuda::upload(host.data(), host.size() * sizeof(int64_t));
    }
    v.d_len = static_cast<const int64_t*>(device_copy_.get());
    v.d_start = v.d_len + n;
  }
  return v;
}

bool SegmentTable::uniform() const {
  for (auto l : len)
    if (l != len[0]) return false;
  return true;
}

Segs make_segments(std::vector<int64_t> lengths) {
  auto t = std::make_shared<SegmentTable>();
  SB_CHECK(!lengths.empty(), "[segments] expected at least one segment");
  t->start.resize(lengths.size());
  int64_t acc = 0;
  for (size_t i = 0; i < lengths.size(); ++i) {
    SB_CHECK(lengths[i] > 0, "[segments] segment {} has length {}, expected > 0", i, lengths[i]);
    t->start[i] = acc;
    acc += lengths[i];
  }
  t->len = std::move(lengths);
  t->total = acc;
  return t;
}

Segs uniform_segments(int64_t count, int64_t length) { return make_segments(std::vector<int64_t>(count, length)); }

int64_t ragged_channels(const char* op, const Tensor& x, const Segs& s) {
  SB_CHECK(s != nullptr, "[{}] expected a segment table", op);
  const int64_t n = x.numel();
  SB_CHECK(n % s->total == 0, "[{}] expected a ragged tensor of C x {} frames, got {}", op, s->total, x.describe());
  if (x.dim() == 3)
    SB_CHECK(s->uniform() && x.size(0) == s->count() && x.size(2) == s->len[0],
             "[{}] expected shape ({}, C, {}) for a uniform segment table, got {}", op, s->count(), s->len[0],
             x.describe());
  if (x.dim() == 2)
    SB_CHECK(s->count() == 1 && x.size(1) == s->len[0], "[{}] expected shape (C, {}) for one segment, got {}", op,
             s->len[0], x.describe());
  return n / s->total;
}

Shape ragged_shape(const Tensor& like, const Segs& s, int64_t channels) {
  if (like.dim() == 3 && s->uniform()) return {s->count(), channels, s->len[0]};
  if (like.dim() == 2 && s->count() == 1) return {channels, s->len[0]};
  return {channels * s->total};
}

}  // namespace sb
