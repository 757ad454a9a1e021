// The Mixamo skeleton's entity neighbourhoods (SPEC §3: 24 joints at tree distance <= 2, 4 contact
// entities copying their joint's list, the root entity), as CSR lists: the shapes both skeleton-conv
// benchmarks (CPU and CUDA) time. Header-only so the benches stay independent of model/.
#pragma once
#include <cstdint>
#include <set>
#include <vector>

namespace sb::bench {

struct Topology {
  int64_t entities = 0;
  std::vector<int32_t> ptr, idx;
};

inline Topology mixamo_topology() {
  const std::vector<int> parents = {-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 13, 16, 17, 18, 13, 20, 21, 22};
  const std::vector<int> contact_joints = {5, 10, 4, 9};  // LeftToe_End, RightToe_End, LeftToeBase, RightToeBase
  const int J = static_cast<int>(parents.size()), nc = static_cast<int>(contact_joints.size()), E = J + nc + 1;
  // Tree distances by breadth-first search over the undirected skeleton.
  std::vector<std::vector<int>> adj(J);
  for (int j = 1; j < J; ++j) {
    adj[j].push_back(parents[j]);
    adj[parents[j]].push_back(j);
  }
  std::vector<std::set<int>> N(E);
  for (int x = 0; x < J; ++x) {
    std::vector<int> dist(J, -1), queue = {x};
    dist[x] = 0;
    for (size_t q = 0; q < queue.size(); ++q)
      for (int y : adj[queue[q]])
        if (dist[y] < 0) {
          dist[y] = dist[queue[q]] + 1;
          queue.push_back(y);
        }
    for (int j = 0; j < J; ++j)
      if (dist[j] <= 2) N[x].insert(j);
  }
  for (int c = 0; c < nc; ++c) {  // contacts join their joint's list and copy it
    N[contact_joints[c]].insert(J + c);
    N[J + c] = N[contact_joints[c]];
  }
  const int r = E - 1;
  std::set<int> Sr = N[0];
  for (int c = 0; c < nc; ++c) Sr.insert(J + c);
  for (int x : Sr) N[x].insert(r);
  N[r] = Sr;
  N[r].insert(r);
  Topology t;
  t.entities = E;
  t.ptr.push_back(0);
  for (int e = 0; e < E; ++e) {
    t.idx.insert(t.idx.end(), N[e].begin(), N[e].end());
    t.ptr.push_back(static_cast<int32_t>(t.idx.size()));
  }
  return t;
}

}  // namespace sb::bench
