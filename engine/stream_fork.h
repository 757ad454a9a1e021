// Two branches of work on one CUDA device (docs/cuda.md, "Two stages at once"): the trainer's critic step
// computes each stage's loss and critic gradients on its own stream, since the stages of a group share no
// tensor there. A StreamFork marks the point both branches start from; work queued before side() is the
// main branch, work after it (up to join()) the side branch, which waits only for the fork point; join()
// makes later work wait for both. Inside a CUDA graph capture the two branches become parallel paths of
// the graph. On the CPU a fork does nothing.
//
// What a caller keeps to: each branch reads only tensors made before the fork or in its own branch; no
// host read of the other branch's results before join(). While the fork is open, freed blocks are held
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
  void side();  // this thread's later work goes to the side branch (once per fork)
  void join();  // later work waits for both branches; also done by the destructor
  StreamFork(const StreamFork&) = delete;
  StreamFork& operator=(const StreamFork&) = delete;

 private:
  Device device_;
  bool open_ = false, on_side_ = false;
};

}  // namespace sb
