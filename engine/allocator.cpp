// Size-class caching allocator for CPU (and, through kernels/cuda_backend.h, CUDA) memory.
// Requests are rounded up to a size class (64-byte multiples below 64 KiB, then quarter powers of two),
// and each class keeps a free list; blocks are 64-byte aligned. Under AddressSanitizer, cached blocks are
// poisoned, so a use after free is still reported although the memory stays in the pool.
// SKELBLEND_NO_POOL=1 bypasses the pool (every request goes to the system). Private pools (allocator.h)
// keep their own free lists and an owner table, so a block finds its way back to the pool it came from.
#include "engine/allocator.h"

#include <cstdlib>
#include <map>
#include <mutex>
#include <new>
#include <unordered_map>
#include <vector>

#include "base/check.h"
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/asan_interface.h>
#define SB_POISON(p, n) ASAN_POISON_MEMORY_REGION(p, n)
#define SB_UNPOISON(p, n) ASAN_UNPOISON_MEMORY_REGION(p, n)
#else
#define SB_POISON(p, n) ((void)(p), (void)(n))
#define SB_UNPOISON(p, n) ((void)(p), (void)(n))
#endif
#include "kernels/cuda_backend.h"

namespace sb {

namespace {

size_t size_class(size_t bytes) {
  if (bytes == 0) bytes = 1;
  if (bytes <= 65536) return (bytes + 63) & ~size_t(63);
  size_t p = 65536;
  while (p < bytes) p <<= 1;
  // quarter steps between p/2 and p keep the waste below 25%
  size_t q = p / 8;
  size_t c = p / 2;
  while (c < bytes) c += q;
  return c;
}

struct Pool {
  // At exit the cached CPU blocks go back to the system, so leak checkers see a clean heap. CUDA blocks
  // are left to the driver: the CUDA runtime may already be torn down by then.
  explicit Pool(Device d) : device(d) {}
  ~Pool();
  Device device;
  std::mutex mu;
  std::map<size_t, std::vector<void*>> free_lists;
  AllocatorStats stats;
  bool bypass = std::getenv("SKELBLEND_NO_POOL") != nullptr;
  struct Private {
    std::map<size_t, std::vector<void*>> free_lists;
    size_t blocks = 0;
  };
  std::unordered_map<uint64_t, Private> privates;
  std::unordered_map<void*, uint64_t> owner;  // block -> private pool (pools destroyed since: not in privates)
  uint64_t active = 0, next_id = 1;
  int defer_depth = 0;
  std::vector<std::pair<void*, size_t>> deferred;  // (block, requested bytes) freed while deferral was on
};

Pool& pool(Device d) {
  static Pool cpu(Device::CPU), cuda(Device::CUDA);
  return d == Device::CPU ? cpu : cuda;
}

void* system_alloc(Device d, size_t bytes) {
  if (d == Device::CUDA) return cuda::device_malloc(bytes);
  void* p = std::aligned_alloc(64, bytes);
  if (!p) SB_FAIL("[allocator] out of memory allocating {} bytes", bytes);
  return p;
}
void system_free(Device d, void* p) {
  if (d == Device::CUDA)
    cuda::device_free(p);
  else
    std::free(p);
}

Pool::~Pool() {
  if (device != Device::CPU) return;
  for (auto& [cls, list] : free_lists)
    for (void* p : list) {
      SB_UNPOISON(p, cls);
      std::free(p);
    }
}

}  // namespace

void* pool_allocate(Device device, size_t bytes) {
  Pool& P = pool(device);
  const size_t cls = size_class(bytes);
  std::lock_guard<std::mutex> lock(P.mu);
  P.stats.live_bytes += cls;
  if (P.active) {
    Pool::Private& pp = P.privates.at(P.active);
    auto it = pp.free_lists.find(cls);
    if (it != pp.free_lists.end() && !it->second.empty()) {
      void* p = it->second.back();
      it->second.pop_back();
      P.stats.pool_hits++;
      if (device == Device::CPU) SB_UNPOISON(p, cls);
      return p;
    }
    P.stats.system_allocs++;
    P.stats.system_bytes += cls;
    void* p = system_alloc(device, cls);
    P.owner[p] = P.active;
    pp.blocks++;
    return p;
  }
  if (!P.bypass) {
    auto it = P.free_lists.find(cls);
    if (it != P.free_lists.end() && !it->second.empty()) {
      void* p = it->second.back();
      it->second.pop_back();
      P.stats.pool_hits++;
      P.stats.cached_bytes -= cls;
      if (device == Device::CPU) SB_UNPOISON(p, cls);
      return p;
    }
  }
  P.stats.system_allocs++;
  P.stats.system_bytes += cls;
  return system_alloc(device, cls);
}

namespace {
void release_locked(Pool& P, Device device, void* ptr, size_t bytes) {
  const size_t cls = size_class(bytes);
  P.stats.live_bytes -= cls;
  if (!P.owner.empty()) {
    auto o = P.owner.find(ptr);
    if (o != P.owner.end()) {
      auto pp = P.privates.find(o->second);
      if (pp == P.privates.end()) {  // its pool is gone: back to the system
        P.owner.erase(o);
        system_free(device, ptr);
      } else {
        if (device == Device::CPU) SB_POISON(ptr, cls);
        pp->second.free_lists[cls].push_back(ptr);
      }
      return;
    }
  }
  if (P.bypass) {
    system_free(device, ptr);
    return;
  }
  if (device == Device::CPU) SB_POISON(ptr, cls);
  P.free_lists[cls].push_back(ptr);
  P.stats.cached_bytes += cls;
}
}  // namespace

void pool_release(Device device, void* ptr, size_t bytes) {
  if (!ptr) return;
  Pool& P = pool(device);
  std::lock_guard<std::mutex> lock(P.mu);
  if (P.defer_depth > 0) {
    P.deferred.emplace_back(ptr, bytes);
    return;
  }
  release_locked(P, device, ptr, bytes);
}

void begin_deferred_release(Device device) {
  Pool& P = pool(device);
  std::lock_guard<std::mutex> lock(P.mu);
  ++P.defer_depth;
}

void end_deferred_release(Device device) {
  Pool& P = pool(device);
  std::lock_guard<std::mutex> lock(P.mu);
  SB_CHECK(P.defer_depth > 0, "[allocator] end_deferred_release without a begin");
  if (--P.defer_depth > 0) return;
  // In the order they were freed, so the free lists end as an undeferred run would leave them.
  for (const auto& [p, bytes] : P.deferred) release_locked(P, device, p, bytes);
  P.deferred.clear();
}

AllocatorStats allocator_stats(Device device) {
  Pool& P = pool(device);
  std::lock_guard<std::mutex> lock(P.mu);
  return P.stats;
}

void allocator_release_cached(Device device) {
  Pool& P = pool(device);
  std::lock_guard<std::mutex> lock(P.mu);
  for (auto& [cls, list] : P.free_lists)
    for (void* p : list) {
      if (device == Device::CPU) SB_UNPOISON(p, cls);
      system_free(device, p);
    }
  P.free_lists.clear();
  P.stats.cached_bytes = 0;
}

uint64_t create_private_pool(Device device) {
  Pool& P = pool(device);
  std::lock_guard<std::mutex> lock(P.mu);
  const uint64_t id = P.next_id++;
  P.privates[id];
  return id;
}

void set_active_private_pool(Device device, uint64_t id) {
  Pool& P = pool(device);
  std::lock_guard<std::mutex> lock(P.mu);
  SB_CHECK(id == 0 || P.privates.count(id), "[allocator] private pool {} does not exist", id);
  P.active = id;
}

uint64_t active_private_pool(Device device) {
  Pool& P = pool(device);
  std::lock_guard<std::mutex> lock(P.mu);
  return P.active;
}

void destroy_private_pool(Device device, uint64_t id) {
  Pool& P = pool(device);
  std::lock_guard<std::mutex> lock(P.mu);
  auto it = P.privates.find(id);
  if (it == P.privates.end()) return;
  if (P.active == id) P.active = 0;
  for (auto& [cls, list] : it->second.free_lists)
    for (void* p : list) {
      if (device == Device::CPU) SB_UNPOISON(p, cls);
      P.owner.erase(p);
      system_free(device, p);
    }
  P.privates.erase(it);
}

size_t private_pool_blocks(Device device, uint64_t id) {
  Pool& P = pool(device);
  std::lock_guard<std::mutex> lock(P.mu);
  auto it = P.privates.find(id);
  return it == P.privates.end() ? 0 : it->second.blocks;
}

}  // namespace sb
