// Skeleton topology for the skeleton-aware convolutions (SPEC §3) and the channel widths of the stacks
// (SPEC §4): neighbour lists over the entities (joints, then contact entities, then the root entity), the
// engine's block-sparse conv geometry built from them, and the per-entity channel counts of G, D and the
// gamma/beta stacks. Checked by tests/model/test_topology.cpp against SPEC §3's Mixamo sets and hand-built
// small skeletons.
#pragma once
#include <cstdint>
#include <vector>

#include "engine/conv_topology.h"
#include "model/config/option_defaults.h"

namespace sb::model {

// The options neighbour_dist and enforce_contact (defaults from model/config/option_list.h; Settings::topology()).
struct TopologyOptions {
  int neighbour_dist = option_default::neighbour_dist;     // joints within this tree distance read each other
  bool enforce_contact = option_default::enforce_contact;  // the root entity also reads (and is read by) every
                                                           // contact entity
};

// Entity ids: joints 0..J-1, contacts J..J+n_c-1 (in contact order), the root entity E-1 (E = J + n_c + 1).
struct SkeletonTopology {
  int joints = 0, contacts = 0;
  std::vector<int> parents;         // parents[0] = -1, parents[i] < i
  std::vector<int> contact_joints;  // joint index of each contact, in contact order
  TopologyOptions options;
  std::vector<std::vector<int>> neighbours;  // neighbours[e]: sorted input entities output entity e reads

  int entities() const { return joints + contacts + 1; }
  int contact_entity(int c) const { return joints + c; }
  int root_entity() const { return joints + contacts; }
  // Σ|N(e)|: the number of (output, input) entity blocks the mask keeps.
  int64_t mask_blocks() const;
  // Dense E x E 0/1 mask, row-major [e_out * E + e_in]: 1 iff e_in ∈ N(e_out).
  std::vector<uint8_t> entity_mask() const;
};

// Tree distances between all joints (BFS over the undirected parent tree), row-major J x J.
std::vector<int> joint_distances(const std::vector<int>& parents);

// The neighbour lists of SPEC §3. Throws sb::Error ("[topology] ...") on an invalid parents array, a
// contact on a joint that does not exist, or a negative neighbour_dist.
std::vector<std::vector<int>> neighbour_lists(const std::vector<int>& parents, const std::vector<int>& contact_joints,
                                              const TopologyOptions& options = {});
SkeletonTopology build_topology(const std::vector<int>& parents, const std::vector<int>& contact_joints,
                                const TopologyOptions& options = {});

// The engine geometry of one skeleton conv: output entity e reads the cin_per input channels of every
// entity in neighbours[e], cout_per output channels per entity.
Topology conv_topology(const std::vector<std::vector<int>>& neighbours, int64_t cout_per, int64_t cin_per,
                       int64_t ksize = 5);

// ---- channel widths (SPEC §4) ----------------------------------------------------------------------

// Smallest multiple of `entities` that is >= width (the block-sparse layout needs equal blocks).
int64_t round_up_to_entities(int64_t width, int64_t entities);

// A stack of skeleton convs: layer l maps per_entity[l] -> per_entity[l + 1] channels per entity. A critic
// adds one plain (dense) conv from the last width to final_plain_out channels (0: none).
struct StackWidths {
  int64_t entities = 1;
  std::vector<int64_t> per_entity;
  int64_t final_plain_out = 0;

  int64_t skeleton_layers() const { return static_cast<int64_t>(per_entity.size()) - 1; }
  int64_t channels(int64_t boundary) const { return per_entity.at(static_cast<size_t>(boundary)) * entities; }
  // Total output channels of the whole stack.
  int64_t out_channels() const { return final_plain_out > 0 ? final_plain_out : channels(skeleton_layers()); }
};

// The hidden widths before rounding: [C, 128, 256, 256, C].
inline const std::vector<int64_t>& default_hidden_widths() {
  static const std::vector<int64_t> h{128, 256, 256};
  return h;
}

// c_in -> hidden... -> c_out, hidden widths rounded up to multiples of E. c_in and c_out must already be
// multiples of E (C = 6E for motion features, C_m = qE or C for id maps).
StackWidths stack_widths(int64_t entities, int64_t c_in, int64_t c_out,
                         const std::vector<int64_t>& hidden = default_hidden_widths());
// G_s: C -> 145 -> 261 -> 261 -> C for Mixamo (6/5/9/9/6 per entity).
StackWidths generator_widths(int64_t entities, int64_t channels);
// D_s: the same trunk up to the last hidden width (C -> 145 -> 261 -> 261), then a plain 261 -> 1 conv.
StackWidths critic_widths(int64_t entities, int64_t channels);
// Gamma_s / B_s: C_m -> 145 -> 261 -> 261 -> C.
StackWidths modulation_widths(int64_t entities, int64_t map_channels, int64_t channels);

// One engine geometry per layer of the stack (the plain critic head as a dense conv).
std::vector<Topology> stack_topologies(const std::vector<std::vector<int>>& neighbours, const StackWidths& widths,
                                       int64_t ksize = 5);

}  // namespace sb::model
