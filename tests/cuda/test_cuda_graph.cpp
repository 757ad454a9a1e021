// Captured training steps (engine/cuda_graph.h, Trainer::set_cuda_graphs) against eager ones on the same
// GPU: the same losses every iteration and the same weights, bit for bit, through group changes; the graph
// holds the iteration's launches; the private pool keeps its blocks away from ordinary allocations; a
// host copy inside a capture is refused; Adam's multi-tensor step replays as one launch with per-tensor
// bits. Tag [cuda]: skipped without a GPU (SKELBLEND_REQUIRE_GPU=1 fails).
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "engine/adam.h"
#include "engine/allocator.h"
#include "engine/cuda_graph.h"
#include "engine/ops.h"
#include "model/train/trainer.h"
#include "support/cuda.h"
#include "support/data.h"
#include "support/kernel_test.h"
#include "support/trainer_fixtures.h"

using namespace sb;

namespace {

model::Options graph_options() {
  model::Options o = model::Options::preset("quick");
  o.set("iterations", "4");
  o.set("stages", "3");
  o.set("group_size", "2");  // groups [1,2] and [3]: a recapture at the group change, a frozen stage after
  o.set("critic_steps", "2");
  return o;
}

}  // namespace

TEST_CASE("cuda graph: replayed training iterations equal eager ones bit for bit", "[cuda][slow]") {
  SB_REQUIRE_CUDA();
  SB_REQUIRE_DATA(dir);
  const model::Options o = graph_options();
  model::Trainer eager(test::xia_pair(dir, o, 60, 52), o, Device::CUDA),
      graph(test::xia_pair(dir, o, 60, 52), o, Device::CUDA);
  CHECK(graph.cuda_graphs() == cuda_graphs_requested());  // the default: on unless SKELBLEND_CUDA_GRAPHS=0
  eager.set_cuda_graphs(false);
  graph.set_cuda_graphs(true);
  REQUIRE(graph.cuda_graphs());
  REQUIRE(!eager.cuda_graphs());
  REQUIRE(graph.groups().size() == 2);
  std::vector<model::StepLosses> le, lg;
  std::vector<size_t> kernels;  // the captured graph's kernel count, per replayed iteration
  eager.train([&](const model::Progress& p) { le.push_back(p.losses); }, {}, {});
  graph.train(
      [&](const model::Progress& p) {
        lg.push_back(p.losses);
        // Iteration 1 of a group is eager (warm-up), 2 captures and replays, later ones replay.
        if (p.iteration >= 2) {
          REQUIRE(graph.iteration_graph() != nullptr);
          kernels.push_back(graph.iteration_graph()->counts().kernels);
        } else {
          CHECK(graph.iteration_graph() == nullptr);
        }
      },
      {}, {});
  REQUIRE(le.size() == 8);
  REQUIRE(lg.size() == le.size());
  for (size_t i = 0; i < le.size(); ++i) {
    INFO("iteration " << i << ": critic " << le[i].critic << " vs " << lg[i].critic << ", rec " << le[i].reconstruction
                      << " vs " << lg[i].reconstruction);
    CHECK(lg[i].finite());
    CHECK(test::same_losses(le[i], lg[i]));
  }
  CHECK(test::same_bits(test::trainer_weights(eager), test::trainer_weights(graph)));
  CHECK(eager.rng_offset().to_vector() == graph.rng_offset().to_vector());
  REQUIRE(kernels.size() == 6);
  // Two critic steps, a generator and a reconstruction step over two stages: hundreds of launches.
  CHECK(kernels[0] > 200);
  WARN("captured iteration, group 1: " << kernels[0] << " kernels; group 2: " << kernels[3] << " kernels");
  // A different group is a different graph.
  CHECK(kernels[0] != kernels[3]);
}

TEST_CASE("cuda graph: a step is captured once, replays without host work, and may not copy to the host", "[cuda]") {
  SB_REQUIRE_CUDA();
  Tensor x = full({1000}, 1.0, DType::F32, Device::CUDA);
  StepGraph g;
  g.capture([&] { x.copy_(ops::add(ops::mul(x, 2.0), 1.0)); });  // x = 2x + 1, recorded, not run
  CHECK(x.to_vector()[0] == 1.0);
  CHECK(g.counts().kernels >= 2);
  const AllocatorStats before = allocator_stats(Device::CUDA);
  for (int i = 0; i < 3; ++i) g.replay();
  const AllocatorStats after = allocator_stats(Device::CUDA);
  CHECK(after.system_allocs == before.system_allocs);  // replays allocate nothing
  CHECK(after.pool_hits == before.pool_hits);
  CHECK(x.to_vector()[999] == 15.0);  // 1 -> 3 -> 7 -> 15
  StepGraph bad;
  CHECK_THROWS_WITH(bad.capture([&] { (void)x.to_vector(); }), Catch::Contains("[cuda_graph]"));
  CHECK(!bad.captured());
  // Work after a refused capture runs normally.
  CHECK(ops::add(x, 1.0).to_vector()[0] == 16.0);
}

TEST_CASE("cuda graph: Adam's multi-tensor step replays in two kernels, with per-tensor bits", "[cuda]") {
  SB_REQUIRE_CUDA();
  // Parameters of ragged sizes (one of several blocks), stepped with fixed gradients: the reference per
  // tensor and eager, the multi-tensor optimizer eager once (its table is built there) and then captured
  // and replayed; a fresh optimizer captured at its first step falls back to per-tensor launches.
  const std::vector<Shape> shapes{{1}, {3, 7}, {5000}, {2049}};
  auto params = [&] {
    std::vector<Tensor> ps;
    for (size_t i = 0; i < shapes.size(); ++i) {
      int64_t n = 1;
      for (auto d : shapes[i]) n *= d;
      ps.push_back(from_vector(test::random_vec<double>(static_cast<size_t>(n), 40 + static_cast<unsigned>(i)),
                               shapes[i], DType::F32)
                       .to(Device::CUDA)
                       .set_requires_grad(true));
    }
    return ps;
  };
  std::vector<Tensor> pe = params(), pm = params(), pf = params();
  for (auto* ps : {&pe, &pm, &pf})
    for (size_t i = 0; i < ps->size(); ++i)
      (*ps)[i].set_grad(from_vector(test::random_vec<double>(static_cast<size_t>((*ps)[i].numel()),
                                                             60 + static_cast<unsigned>(i), -2, 2),
                                    (*ps)[i].shape(), DType::F32)
                            .to(Device::CUDA));
  const AdamOptions h{1e-2, 0.9, 0.999, 1e-8};
  Adam each(pe, h), multi(pm, h), fresh(pf, h);
  each.set_per_tensor(true);
  for (int k = 0; k < 3; ++k) each.step();
  multi.step();
  StepGraph g, gf;
  g.capture([&] { multi.step(); });
  CHECK(g.counts().kernels == 2);  // increment_step and one adam_update_multi
  g.replay();
  g.replay();
  gf.capture([&] { fresh.step(); });
  CHECK(gf.counts().kernels == 1 + shapes.size());
  gf.replay();
  gf.replay();
  gf.replay();
  for (size_t i = 0; i < shapes.size(); ++i) {
    INFO("parameter " << i);
    CHECK(test::same_bits(pm[i].to_vector(), pe[i].to_vector()));
    CHECK(test::same_bits(multi.groups()[0].m[i].to_vector(), each.groups()[0].m[i].to_vector()));
    CHECK(test::same_bits(multi.groups()[0].v[i].to_vector(), each.groups()[0].v[i].to_vector()));
    CHECK(test::same_bits(pf[i].to_vector(), pe[i].to_vector()));
  }
}

// The switch itself needs no GPU: capture is the default, SKELBLEND_CUDA_GRAPHS=0 turns it off, and a
// CPU trainer never captures whatever it says.
TEST_CASE("cuda graph: on unless SKELBLEND_CUDA_GRAPHS=0, never on the CPU", "[cuda_graph]") {
  const char* was = std::getenv("SKELBLEND_CUDA_GRAPHS");
  const std::string saved = was ? was : "";
  ::unsetenv("SKELBLEND_CUDA_GRAPHS");
  CHECK(cuda_graphs_requested());
  ::setenv("SKELBLEND_CUDA_GRAPHS", "1", 1);
  CHECK(cuda_graphs_requested());
  ::setenv("SKELBLEND_CUDA_GRAPHS", "0", 1);
  CHECK_FALSE(cuda_graphs_requested());
  ::unsetenv("SKELBLEND_CUDA_GRAPHS");
  SB_REQUIRE_DATA(dir);
  const model::Options o = graph_options();
  model::Trainer cpu(test::xia_pair(dir, o, 24, 20), o, Device::CPU);
  CHECK_FALSE(cpu.cuda_graphs());
  if (was) ::setenv("SKELBLEND_CUDA_GRAPHS", saved.c_str(), 1);
}
