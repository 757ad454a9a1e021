// The geometry of a skeleton convolution: entity blocks of input and output channels, the kernel size,
// and which input entities each output entity reads (the neighbour mask of SPEC §3, as CSR lists).
// A plain dense conv is one entity on each side.
#pragma once
#include <memory>
#include <vector>

#include "engine/tensor.h"
#include "kernels/skeleton_conv.h"

namespace sb {

struct ConvTopology {
  int64_t entities_out = 1, entities_in = 1, cout_per = 1, cin_per = 1, ksize = 5;
  std::vector<int32_t> nbr_ptr{0, 1}, nbr_idx{0};
  std::vector<int32_t> rev_ptr{0, 1}, rev_idx{0};  // the transposed lists (kernels/skeleton_conv.h)

  int64_t cout() const { return entities_out * cout_per; }
  int64_t cin() const { return entities_in * cin_per; }
  int64_t pad() const { return (ksize - 1) / 2; }
  kern::SkelConvGeom geom() const;
  // The geometry for kernels of `device`: on CUDA the lists also have device copies (uploaded once, on
  // first use; safe to call from several threads at once).
  kern::SkelConvGeom geom(Device device) const;
  // Fills rev_ptr/rev_idx from nbr_ptr/nbr_idx (the factories call it).
  void build_reverse();
  // Dense 0/1 mask of shape (cout, cin, ksize): the composite path's W (.) M and the tests' reference.
  Tensor mask(DType dtype) const;
  // Number of weights inside the mask (for FLOP counts).
  int64_t masked_weights() const;

  static std::shared_ptr<const ConvTopology> dense(int64_t cout, int64_t cin, int64_t ksize);
  // neighbours[e] lists the input entities output entity e reads.
  static std::shared_ptr<const ConvTopology> from_neighbours(const std::vector<std::vector<int>>& neighbours,
                                                             int64_t entities_in, int64_t cout_per, int64_t cin_per,
                                                             int64_t ksize);

 private:
  // [nbr_ptr | nbr_idx | rev_ptr | rev_idx] on the GPU; read and set with std::atomic_load/store.
  mutable std::shared_ptr<void> device_copy_;
};
using Topology = std::shared_ptr<const ConvTopology>;

}  // namespace sb
