// Pooled allocators. Freed blocks go back to a per-size free list and are reused, so after a warm-up
// step a training step takes nothing new from the system (the counters below prove it in
// tests/engine/test_tensor.cpp and test_training_step.cpp) — the precondition for capturing a step as a CUDA graph
// later.
#pragma once
#include <cstddef>
#include <cstdint>

#include "engine/dtype.h"

namespace sb {

struct AllocatorStats {
  uint64_t system_allocs = 0;  // blocks taken from the system (malloc / cudaMalloc)
  uint64_t system_bytes = 0;   // bytes taken from the system, in total
  uint64_t pool_hits = 0;      // requests served from the free lists
  uint64_t live_bytes = 0;     // bytes handed out and not yet returned
  uint64_t cached_bytes = 0;   // bytes sitting in the free lists
};

void* pool_allocate(Device device, size_t bytes);
void pool_release(Device device, void* ptr, size_t bytes);
AllocatorStats allocator_stats(Device device);
// Gives every cached block back to the system (tests, or before a long idle phase).
void allocator_release_cached(Device device);

// Private pools, for captured CUDA graphs (engine/cuda_graph.h): while a private pool is active on a
// device, that device's allocations come from it (its own free lists, else the system), and a block it
// handed out goes back to it when freed, whenever that happens — its blocks are never given to ordinary
// allocations, so a graph that keeps replaying into them owns them for its whole life. Destroying the
// pool gives its free blocks back to the system; blocks still held are given back when released.
// SKELBLEND_NO_POOL does not apply to private pools (a block freed during a capture must stay reserved).
uint64_t create_private_pool(Device device);
void set_active_private_pool(Device device, uint64_t id);  // 0: none (ordinary allocation)
uint64_t active_private_pool(Device device);
void destroy_private_pool(Device device, uint64_t id);
size_t private_pool_blocks(Device device, uint64_t id);  // blocks it owns (held or free), for tests

// Deferred release (engine/stream_fork.h): while deferral is on for a device (begin/end nest), blocks
// freed there are held back and reach their free lists only when the outermost end_deferred_release runs,
// so no block is handed to one branch of a stream fork while the other may still be using it.
void begin_deferred_release(Device device);
void end_deferred_release(Device device);

}  // namespace sb
