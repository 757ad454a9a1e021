// Skeleton-conv geometry helpers (engine/conv_topology.h).
#include "engine/conv_topology.h"

#include <algorithm>
#include <mutex>

#include "kernels/cuda_backend.h"

namespace sb {

kern::SkelConvGeom ConvTopology::geom() const {
  kern::SkelConvGeom g;
  g.entities_out = entities_out;
  g.entities_in = entities_in;
  g.cout_per = cout_per;
  g.cin_per = cin_per;
  g.ksize = ksize;
  g.nbr_ptr = nbr_ptr.data();
  g.nbr_idx = nbr_idx.data();
  g.rev_ptr = rev_ptr.data();
  g.rev_idx = rev_idx.data();
  return g;
}

kern::SkelConvGeom ConvTopology::geom(Device device) const {
  kern::SkelConvGeom g = geom();
  if (device != Device::CUDA) return g;
  const std::vector<int32_t>* parts[4] = {&nbr_ptr, &nbr_idx, &rev_ptr, &rev_idx};
  // Several threads may ask at once (concurrent inference requests on one model): the first one uploads
  // under the lock, the others then read the finished copy. The upload is queued on the uploading
  // thread's CUDA stream, so it is waited for before it is published: the next reader may be a kernel on
  // another thread's stream.
  std::shared_ptr<void> copy = std::atomic_load(&device_copy_);
  if (!copy) {
    static std::mutex mu;
    std::lock_guard<std::mutex> lock(mu);
    copy = std::atomic_load(&device_copy_);
    if (!copy) {
      std::vector<int32_t> host;
      for (auto* p : parts) host.insert(host.end(), p->begin(), p->end());
      copy = cuda::upload(host.data(), host.size() * sizeof(int32_t));
      cuda::synchronize();
      std::atomic_store(&device_copy_, copy);
    }
  }
  const int32_t* base = static_cast<const int32_t*>(copy.get());
  const int32_t** out[4] = {&g.d_nbr_ptr, &g.d_nbr_idx, &g.d_rev_ptr, &g.d_rev_idx};
  for (int i = 0; i < 4; ++i) {
    *out[i] = base;
    base += parts[i]->size();
  }
  return g;
}

void ConvTopology::build_reverse() {
  kern::SkelConvGeom g = geom();
  g.rev_ptr = g.rev_idx = nullptr;
  kern::skeleton_conv_reverse_lists(g, &rev_ptr, &rev_idx);
}

Tensor ConvTopology::mask(DType dtype) const {
  std::vector<double> m(static_cast<size_t>(cout() * cin() * ksize), 0.0);
  for (int64_t e = 0; e < entities_out; ++e)
    for (int32_t p = nbr_ptr[e]; p < nbr_ptr[e + 1]; ++p) {
      const int64_t j = nbr_idx[p];
      for (int64_t o = e * cout_per; o < (e + 1) * cout_per; ++o)
        for (int64_t i = j * cin_per; i < (j + 1) * cin_per; ++i)
          for (int64_t k = 0; k < ksize; ++k) m[(o * cin() + i) * ksize + k] = 1.0;
    }
  return from_vector(m, {cout(), cin(), ksize}, dtype);
}

int64_t ConvTopology::masked_weights() const {
  return static_cast<int64_t>(nbr_idx.size()) * cout_per * cin_per * ksize;
}

std::shared_ptr<const ConvTopology> ConvTopology::dense(int64_t cout, int64_t cin, int64_t ksize) {
  auto t = std::make_shared<ConvTopology>();
  t->cout_per = cout;
  t->cin_per = cin;
  t->ksize = ksize;
  SB_CHECK(ksize % 2 == 1 && ksize >= 1, "[skeleton_conv] expected an odd kernel size, got {}", ksize);
  t->build_reverse();
  return t;
}

std::shared_ptr<const ConvTopology> ConvTopology::from_neighbours(const std::vector<std::vector<int>>& neighbours,
                                                                  int64_t entities_in, int64_t cout_per,
                                                                  int64_t cin_per, int64_t ksize) {
  SB_CHECK(ksize % 2 == 1 && ksize >= 1, "[skeleton_conv] expected an odd kernel size, got {}", ksize);
  auto t = std::make_shared<ConvTopology>();
  t->entities_out = static_cast<int64_t>(neighbours.size());
  t->entities_in = entities_in;
  t->cout_per = cout_per;
  t->cin_per = cin_per;
  t->ksize = ksize;
  t->nbr_ptr.assign(1, 0);
  t->nbr_idx.clear();
  for (size_t e = 0; e < neighbours.size(); ++e) {
    std::vector<int> row = neighbours[e];
    std::sort(row.begin(), row.end());
    row.erase(std::unique(row.begin(), row.end()), row.end());
    for (int j : row) {
      SB_CHECK(j >= 0 && j < entities_in, "[skeleton_conv] neighbour {} of entity {} outside [0, {})", j, e,
               entities_in);
      t->nbr_idx.push_back(j);
    }
    t->nbr_ptr.push_back(static_cast<int32_t>(t->nbr_idx.size()));
  }
  t->build_reverse();
  return t;
}

}  // namespace sb
