// Stream forks (engine/stream_fork.h) on the CPU: the allocator's deferred release holds freed blocks back
// until the fork's end and then returns them in order; a CPU fork does nothing but keeps the branch order
// rules; and the trainer's per-stage, per-term steps (the path the GPU runs on up to four streams) train
// the bits of the summed ones.
// The CUDA fork on a card: tests/cuda/test_cuda_stream_fork.cpp.
#include <catch2/catch.hpp>

#include "engine/allocator.h"
#include "engine/stream_fork.h"
#include "support/data.h"
#include "support/stage_streams.h"

using namespace sb;

TEST_CASE("deferred release: freed blocks wait for the outermost end, then return in order") {
  const size_t bytes = 4096 + 64 * 7;  // a size class of its own in this test
  void* a = pool_allocate(Device::CPU, bytes);
  void* b = pool_allocate(Device::CPU, bytes);
  begin_deferred_release(Device::CPU);
  begin_deferred_release(Device::CPU);
  pool_release(Device::CPU, a, bytes);
  pool_release(Device::CPU, b, bytes);
  void* c = pool_allocate(Device::CPU, bytes);  // neither held-back block may come back yet
  CHECK(c != a);
  CHECK(c != b);
  end_deferred_release(Device::CPU);  // inner end: still held
  void* d = pool_allocate(Device::CPU, bytes);
  CHECK(d != a);
  CHECK(d != b);
  end_deferred_release(Device::CPU);
  // Released a then b: the free list hands back b first, as an undeferred run would.
  void* e = pool_allocate(Device::CPU, bytes);
  void* f = pool_allocate(Device::CPU, bytes);
  CHECK(e == b);
  CHECK(f == a);
  for (void* p : {c, d, e, f}) pool_release(Device::CPU, p, bytes);
  CHECK_THROWS_WITH(end_deferred_release(Device::CPU), Catch::Contains("[allocator] end_deferred_release"));
}

TEST_CASE("stream fork: on the CPU a fork, its side branch and its join change nothing") {
  const size_t bytes = 4096 + 64 * 9;
  void* a = pool_allocate(Device::CPU, bytes);
  {
    StreamFork fork(Device::CPU);
    fork.side();
    pool_release(Device::CPU, a, bytes);  // not deferred: the CPU has one stream
    void* b = pool_allocate(Device::CPU, bytes);
    CHECK(b == a);
    pool_release(Device::CPU, b, bytes);
    fork.join();
    fork.join();  // idempotent
  }
  StageStreamsOverride off(false);
  CHECK_FALSE(stage_streams());
  {
    StageStreamsOverride on(true);
    CHECK(stage_streams());
  }
  CHECK_FALSE(stage_streams());
}

TEST_CASE("stream fork: side branches come in increasing order, 1 to 3") {
  StreamFork fork(Device::CPU);
  fork.side(1);
  fork.side(3);
  CHECK_THROWS_WITH(fork.side(2), Catch::Contains("[stream_fork] side(2) after side(3)"));
  StreamFork other(Device::CPU);
  CHECK_THROWS_WITH(other.side(4), Catch::Contains("branches 1..3"));
  CHECK_THROWS_WITH(other.side(0), Catch::Contains("branches 1..3"));
}

TEST_CASE("stage streams: the per-stage steps train the bits of the summed ones") {
  SB_REQUIRE_DATA(dir);
  // Two stages (the critic's four branches) and one (its two terms).
  for (const model::Options& o : {test::two_stage_options(), test::one_stage_options()}) {
    INFO("stages " << o.str("stages"));
    model::Trainer split(test::xia_pair(dir, o, 48, 40), o, Device::CPU),
        summed(test::xia_pair(dir, o, 48, 40), o, Device::CPU);
    test::check_forked_equals_ordered(split, summed, 3);
  }
}
