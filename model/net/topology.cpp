// Neighbour lists, entity masks and stack widths (model/net/topology.h). The construction follows SPEC §3
// step by step, in that order, because the steps do not commute: a contact copies its joint's list after
// it has been added to it, and the root entity is added last to the lists that already hold the contacts.
// Checked by tests/model/test_topology.cpp.
#include "model/net/topology.h"

#include <algorithm>
#include <deque>

#include "base/check.h"

namespace sb::model {

namespace {

void check_parents(const std::vector<int>& parents) {
  SB_CHECK(!parents.empty(), "[topology] a skeleton needs at least one joint");
  SB_CHECK(parents[0] == -1, "[topology] joint 0 must be the root (parent -1), got parent {}", parents[0]);
  for (size_t i = 1; i < parents.size(); ++i)
    SB_CHECK(parents[i] >= 0 && parents[i] < static_cast<int>(i),
             "[topology] joint {} has parent {}; parents must satisfy 0 <= parent < index", i, parents[i]);
}

void sort_unique(std::vector<int>& v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
}

}  // namespace

int64_t SkeletonTopology::mask_blocks() const {
  int64_t n = 0;
  for (const auto& row : neighbours) n += static_cast<int64_t>(row.size());
  return n;
}

std::vector<uint8_t> SkeletonTopology::entity_mask() const {
  const int E = entities();
  std::vector<uint8_t> m(static_cast<size_t>(E) * E, 0);
  for (int e = 0; e < E; ++e)
    for (int j : neighbours[e]) m[static_cast<size_t>(e) * E + j] = 1;
  return m;
}

std::vector<int> joint_distances(const std::vector<int>& parents) {
  check_parents(parents);
  const int J = static_cast<int>(parents.size());
  std::vector<std::vector<int>> adj(J);
  for (int i = 1; i < J; ++i) {
    adj[i].push_back(parents[i]);
    adj[parents[i]].push_back(i);
  }
  // BFS from every joint: J is at most a few hundred, so J^2 is nothing, and BFS (unlike a recursive DFS)
  // cannot overflow the stack on a long chain.
  std::vector<int> dist(static_cast<size_t>(J) * J, -1);
  std::deque<int> queue;
  for (int s = 0; s < J; ++s) {
    int* d = &dist[static_cast<size_t>(s) * J];
    d[s] = 0;
    queue.assign(1, s);
    while (!queue.empty()) {
      const int x = queue.front();
      queue.pop_front();
      for (int y : adj[x])
        if (d[y] < 0) {
          d[y] = d[x] + 1;
          queue.push_back(y);
        }
    }
  }
  return dist;
}

std::vector<std::vector<int>> neighbour_lists(const std::vector<int>& parents, const std::vector<int>& contact_joints,
                                              const TopologyOptions& options) {
  check_parents(parents);
  SB_CHECK(options.neighbour_dist >= 0, "[topology] neighbour_dist must be >= 0, got {}", options.neighbour_dist);
  const int J = static_cast<int>(parents.size());
  const int nc = static_cast<int>(contact_joints.size());
  for (int c = 0; c < nc; ++c)
    SB_CHECK(contact_joints[c] >= 0 && contact_joints[c] < J, "[topology] contact {} is on joint {}, outside [0, {})",
             c, contact_joints[c], J);
  const std::vector<int> dist = joint_distances(parents);

  std::vector<std::vector<int>> n(static_cast<size_t>(J + nc + 1));
  // 1. Joints: everything within neighbour_dist in the tree, x itself included.
  for (int x = 0; x < J; ++x)
    for (int j = 0; j < J; ++j)
      if (dist[static_cast<size_t>(x) * J + j] <= options.neighbour_dist) n[x].push_back(j);
  // 2. Contacts, in contact order: the contact joins its joint's list, then copies that list (so a second
  // contact on the same joint sees the first, but not the other way round, exactly as the spec reads).
  for (int c = 0; c < nc; ++c) {
    const int p = contact_joints[c], id = J + c;
    n[p].push_back(id);
    n[id] = n[p];
  }
  // 3. Root entity: S_r = N(0) (∪ all contacts when enforce_contact), taken before r is added anywhere.
  const int r = J + nc;
  std::vector<int> sr = n[0];
  if (options.enforce_contact)
    for (int c = 0; c < nc; ++c) sr.push_back(J + c);
  sort_unique(sr);
  for (int x : sr) n[x].push_back(r);
  n[r] = sr;
  n[r].push_back(r);
  for (auto& row : n) sort_unique(row);
  return n;
}

SkeletonTopology build_topology(const std::vector<int>& parents, const std::vector<int>& contact_joints,
                                const TopologyOptions& options) {
  SkeletonTopology t;
  t.neighbours = neighbour_lists(parents, contact_joints, options);
  t.joints = static_cast<int>(parents.size());
  t.contacts = static_cast<int>(contact_joints.size());
  t.parents = parents;
  t.contact_joints = contact_joints;
  t.options = options;
  return t;
}

Topology conv_topology(const std::vector<std::vector<int>>& neighbours, int64_t cout_per, int64_t cin_per,
                       int64_t ksize) {
  SB_CHECK(!neighbours.empty(), "[topology] no entities");
  SB_CHECK(cout_per >= 1 && cin_per >= 1, "[topology] channels per entity must be >= 1, got {} out, {} in", cout_per,
           cin_per);
  // Skeleton convs map the same entities to themselves, so entities_in = entities_out.
  return ConvTopology::from_neighbours(neighbours, static_cast<int64_t>(neighbours.size()), cout_per, cin_per, ksize);
}

int64_t round_up_to_entities(int64_t width, int64_t entities) {
  SB_CHECK(entities >= 1 && width >= 1, "[topology] width {} and entity count {} must be >= 1", width, entities);
  return (width + entities - 1) / entities * entities;
}

StackWidths stack_widths(int64_t entities, int64_t c_in, int64_t c_out, const std::vector<int64_t>& hidden) {
  SB_CHECK(entities >= 1, "[topology] entity count must be >= 1, got {}", entities);
  SB_CHECK(c_in >= entities && c_in % entities == 0, "[topology] input width {} is not a positive multiple of E = {}",
           c_in, entities);
  SB_CHECK(c_out >= entities && c_out % entities == 0,
           "[topology] output width {} is not a positive multiple of E = {}", c_out, entities);
  StackWidths w;
  w.entities = entities;
  w.per_entity.push_back(c_in / entities);
  for (int64_t h : hidden) w.per_entity.push_back(round_up_to_entities(h, entities) / entities);
  w.per_entity.push_back(c_out / entities);
  return w;
}

StackWidths generator_widths(int64_t entities, int64_t channels) { return stack_widths(entities, channels, channels); }

StackWidths critic_widths(int64_t entities, int64_t channels) {
  // The trunk is G's without its last layer: C -> h1 -> h2 -> h3, then the plain head h3 -> 1.
  const auto& h = default_hidden_widths();
  StackWidths w = stack_widths(entities, channels, round_up_to_entities(h.back(), entities),
                               std::vector<int64_t>(h.begin(), h.end() - 1));
  w.final_plain_out = 1;
  return w;
}

StackWidths modulation_widths(int64_t entities, int64_t map_channels, int64_t channels) {
  return stack_widths(entities, map_channels, channels);
}

std::vector<Topology> stack_topologies(const std::vector<std::vector<int>>& neighbours, const StackWidths& widths,
                                       int64_t ksize) {
  SB_CHECK(static_cast<int64_t>(neighbours.size()) == widths.entities,
           "[topology] {} neighbour lists for a stack over {} entities", neighbours.size(), widths.entities);
  std::vector<Topology> out;
  for (int64_t l = 0; l < widths.skeleton_layers(); ++l)
    out.push_back(conv_topology(neighbours, widths.per_entity[l + 1], widths.per_entity[l], ksize));
  if (widths.final_plain_out > 0)
    out.push_back(ConvTopology::dense(widths.final_plain_out, widths.channels(widths.skeleton_layers()), ksize));
  return out;
}

}  // namespace sb::model
