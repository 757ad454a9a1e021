// The stage-streams comparison both backends run (tests/engine/test_stream_fork.cpp on the CPU,
// tests/cuda/test_cuda_stream_fork.cpp on a card): two trainings of the same options, one with the stages
// of a group forked onto two streams, one in order, compared step by step and weight by weight, bit for bit.
#pragma once
#include <catch2/catch.hpp>

#include "engine/stream_fork.h"
#include "support/kernel_test.h"
#include "support/trainer_fixtures.h"

namespace sb::test {

// Two stages in one group, three critic steps: the smallest training with a fork in every step (four
// branches in a critic step: each stage's Wasserstein term and penalty).
inline model::Options two_stage_options() {
  model::Options o = model::Options::preset("quick");
  o.set("iterations", "3");
  o.set("stages", "2");
  o.set("group_size", "2");
  o.set("critic_steps", "3");
  return o;
}

// One stage: only the critic step forks, into its two terms.
inline model::Options one_stage_options() {
  model::Options o = two_stage_options();
  o.set("stages", "1");
  return o;
}

// Three stages, the trainer put in the second group (stage 3 trained after the frozen 1 and 2): the generator
// step's frozen stages run beside the critic's fakes (Trainer::early_generator_prefix).
inline model::Options frozen_prefix_options() {
  model::Options o = two_stage_options();
  o.set("stages", "3");
  return o;
}
inline void start_second_group(model::Trainer& t) {
  t.state().group = 1;
  t.begin_group();
}

// `iterations` iterations of each (the first of a group runs in order either way): the same losses each
// time and the same weights after.
inline void check_forked_equals_ordered(model::Trainer& forked, model::Trainer& ordered, int iterations) {
  for (int it = 0; it < iterations; ++it) {
    INFO("iteration " << it);
    model::StepLosses lf, lo;
    {
      StageStreamsOverride on(true);
      lf = forked.iterate();
    }
    {
      StageStreamsOverride off(false);
      lo = ordered.iterate();
    }
    CHECK(same_losses(lf, lo));
  }
  CHECK(same_bits(trainer_weights(forked), trainer_weights(ordered)));
}

}  // namespace sb::test
