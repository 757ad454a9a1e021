// Up to four branches of work on one CUDA device (docs/cuda.md, "Two stages at once"): the trainer's steps
// compute each stage's loss and gradients on its own stream, since the stages of a group share no tensor
// there, and the critic step splits each stage once more, into its Wasserstein term and its gradient
// penalty. A StreamFork marks the point every branch starts from; work queued before the first side() is
// the main branch, work after side(b) (up to the next side() or join()) side branch b, which waits only
// for the fork point; join() makes later work wait for all of them. Inside a CUDA graph capture the
// branches become parallel paths of the graph. On the CPU a fork does nothing.
//
// What a caller keeps to: each branch reads only tensors made before the fork or in its own branch; no
// host read of another branch's results before join(). While the fork is open, freed blocks are held
// back (engine/allocator.h: deferred release), so the allocator never hands one branch a block the other
// may still be using. The results are the same bits as the same work done in order: the kernels and
// their arguments do not change, only which stream runs them. Checked by tests/engine/test_stream_fork.cpp
// (CPU: order and bits; CUDA: forked against in-order training, eager and as graphs, on a card).
#pragma once
#include "engine/dtype.h"

namespace sb {

// Whether forks are used: the innermost live StageStreamsOverride's value, else SKELBLEND_STAGE_STREAMS
// (0 turns them off; read once) — so both schedules can be timed from one binary.
bool stage_streams();

class StageStreamsOverride {
 public:
  explicit StageStreamsOverride(bool on);
  ~StageStreamsOverride();
  StageStreamsOverride(const StageStreamsOverride&) = delete;
  StageStreamsOverride& operator=(const StageStreamsOverride&) = delete;

 private:
  int previous_;
};

class StreamFork {
 public:
  explicit StreamFork(Device device);
  ~StreamFork();
  static constexpr int kMaxBranches = 4;  // the main branch and side branches 1..3
  // This thread's later work goes to side branch `branch` (1..3, each at most once, in increasing order).
  void side(int branch = 1);
  void join();  // later work waits for every branch; also done by the destructor
  StreamFork(const StreamFork&) = delete;
  StreamFork& operator=(const StreamFork&) = delete;

 private:
  Device device_;
  bool open_ = false;
  int branch_ = 0;  // the side branch this thread is on (0: the main one)
};

}  // namespace sb
