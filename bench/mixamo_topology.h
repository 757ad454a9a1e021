// The Mixamo skeleton's entity neighbourhoods (SPEC §3: 24 joints at tree distance <= 2, 4 contact
// entities copying their joint's list, the root entity), as CSR lists: the shapes both skeleton-conv
// benchmarks (CPU and CUDA) time. The lists come from model/net/topology.h, the one owner of that rule.
#pragma once
#include <cstdint>
#include <vector>

#include "model/net/topology.h"

namespace sb::bench {

struct Topology {
  int64_t entities = 0;
  std::vector<int32_t> ptr, idx;
};

inline Topology mixamo_topology() {
  const std::vector<int> parents = {-1, 0,  1,  2,  3,  4,  0,  6,  7,  8,  9,  0,
                                    11, 12, 13, 14, 13, 16, 17, 18, 13, 20, 21, 22};
  const std::vector<int> contact_joints = {5, 10, 4, 9};  // LeftToe_End, RightToe_End, LeftToeBase, RightToeBase
  // The lists the network itself uses (model/net/topology.h owns the SPEC §3 rule), as CSR.
  const std::vector<std::vector<int>> N = model::neighbour_lists(parents, contact_joints);
  Topology t;
  t.entities = static_cast<int64_t>(N.size());
  t.ptr.push_back(0);
  for (const auto& row : N) {
    t.idx.insert(t.idx.end(), row.begin(), row.end());
    t.ptr.push_back(static_cast<int32_t>(t.idx.size()));
  }
  return t;
}

}  // namespace sb::bench
