// Private allocator pools (engine/allocator.h), which captured CUDA graphs allocate from: blocks go back
// to the pool they came from whenever they are freed, are never handed to ordinary allocations, and are
// given back when the pool is destroyed. Checked on the CPU pool (the same code serves CUDA).
#include <catch2/catch.hpp>

#include "engine/allocator.h"

using namespace sb;

TEST_CASE("allocator: a private pool keeps its blocks for itself", "[engine]") {
  const size_t bytes = 12345 * 64;  // a size class nothing else in the tests uses
  const uint64_t id = create_private_pool(Device::CPU);
  REQUIRE(id != 0);
  set_active_private_pool(Device::CPU, id);
  CHECK(active_private_pool(Device::CPU) == id);
  void* a = pool_allocate(Device::CPU, bytes);
  set_active_private_pool(Device::CPU, 0);
  CHECK(private_pool_blocks(Device::CPU, id) == 1);
  // Freed outside the capture, the block still returns to its pool ...
  pool_release(Device::CPU, a, bytes);
  // ... so an ordinary request of that size gets another block,
  void* b = pool_allocate(Device::CPU, bytes);
  CHECK(b != a);
  pool_release(Device::CPU, b, bytes);
  // and the pool, active again, reuses its own.
  set_active_private_pool(Device::CPU, id);
  void* c = pool_allocate(Device::CPU, bytes);
  CHECK(c == a);
  set_active_private_pool(Device::CPU, 0);
  // A block still held when its pool goes is given back to the system on release (no reuse, no crash).
  destroy_private_pool(Device::CPU, id);
  CHECK(private_pool_blocks(Device::CPU, id) == 0);
  pool_release(Device::CPU, c, bytes);
  CHECK_THROWS_WITH(set_active_private_pool(Device::CPU, id), Catch::Contains("[allocator] private pool"));
}
