// The CUDA backend end to end, through the engine's ops and the trainer: the same expressions and
// their gradients on CPU and GPU tensors, the fused conv / modulation / gradient-penalty / contact-loss ops, a training
// run on real clips (CPU vs GPU within float32 rounding growth, GPU vs GPU bit for bit), and a GPU model
// file that resumes to the same bytes. Tag [cuda]: skipped without a GPU (SKELBLEND_REQUIRE_GPU=1 on the
// GPU machine makes that a failure). Tolerances: single ops 1e-5 relative (float32), 1e-12 (float64).
#include <cstdio>
#include <fstream>
#include <iterator>

#include "engine/ops.h"
#include "model/file/model_file.h"
#include "model/net/kinematics.h"
#include "model/net/topology.h"
#include "model/train/trainer.h"
#include "support/cuda.h"
#include "support/data.h"
#include "support/gradcheck.h"
#include "support/kernel_test.h"
#include "support/trainer_fixtures.h"

using namespace sb;
using namespace sb::ops;

namespace {

// The engine tests' generator (tests/support/gradcheck.h): magnitudes in [0.05, 1] with random signs,
// away from 0 and the kinks, in dtype dt.
Tensor rand_tensor(const Shape& s, unsigned seed, DType dt) { return test::random_tensor(s, seed, 0.05, 1.0).to(dt); }

// A leaf on `d` holding t's values.
Tensor leaf_on(const Tensor& t, Device d) {
  Tensor x = t.to(d);
  if (x.impl_ptr() == t.impl_ptr()) x = t.clone();
  x.set_requires_grad(true);
  return x;
}

std::string temp_path(const std::string& name) { return "/tmp/skelblend_cuda_test_" + name; }
std::string bytes(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// A small skeleton-like conv geometry: 5 entities in a chain, neighbours at distance 1.
Topology chain_topology(int64_t cout_per, int64_t cin_per, int64_t k) {
  std::vector<std::vector<int>> nb = {{0, 1}, {0, 1, 2}, {1, 2, 3}, {2, 3, 4}, {3, 4}};
  return ConvTopology::from_neighbours(nb, 5, cout_per, cin_per, k);
}

}  // namespace

TEST_CASE("cuda engine: a composite expression and its gradients match the CPU", "[cuda]") {
  SB_REQUIRE_CUDA();
  for (DType dt : {DType::F64, DType::F32}) {
    const double tol = dt == DType::F64 ? 1e-12 : 1e-5;
    Tensor a0 = rand_tensor({3, 4, 5}, 1, dt), b0 = rand_tensor({4, 1}, 2, dt), m0 = rand_tensor({5, 2}, 3, dt);
    auto run = [&](Device d) {
      Tensor a = leaf_on(a0, d), b = leaf_on(b0, d), m = leaf_on(m0, d);
      Tensor h = leaky_relu(add(mul(a, b), 0.3), 0.2);                    // broadcast (4,1) over (3,4,5)
      Tensor p = permute(h, {0, 2, 1});                                   // (3,5,4): a strided view
      Tensor q = matmul(transpose(p, 1, 2), m);                           // (3,4,2)
      Tensor r = concat({exp(mul(q, 0.5)), tanh(slice(h, 2, 1, 4))}, 2);  // (3,4,5)
      Tensor n = norm_over(r, 1);                                         // (3,5)
      Tensor s = add(sum(mul(n, n)), mean(sigmoid(cumsum(r, 2))));
      Tensor mx = sum(max(r, 2));
      Tensor loss = add(s, mx);
      auto g = grad({loss}, {a, b, m});
      return std::vector<std::vector<double>>{loss.to_vector(), g[0].to_vector(), g[1].to_vector(), g[2].to_vector(),
                                              r.to_vector()};
    };
    auto c = run(Device::CPU), u = run(Device::CUDA);
    for (size_t i = 0; i < c.size(); ++i) {
      INFO("output " << i << " dtype " << dtype_name(dt));
      SB_REQUIRE_PARITY(u[i], c[i], tol);
    }
  }
}

TEST_CASE("cuda engine: index ops, casts, fills and copies between devices", "[cuda]") {
  SB_REQUIRE_CUDA();
  Tensor x = rand_tensor({6, 7}, 4, DType::F32);
  Tensor idx = from_indices({5, 0, 0, 3});
  Tensor gx = index_select(x.to(Device::CUDA), 0, idx);
  CHECK(gx.device() == Device::CUDA);
  CHECK(gx.to_vector() == index_select(x, 0, idx).to_vector());
  // A host index out of range fails before the upload (the CUDA kernels could not report it).
  CHECK_THROWS_WITH(index_select(x.to(Device::CUDA), 0, from_indices({6})), Catch::Contains("out of range"));
  Tensor ad = index_add(gx, 0, idx, 6);
  SB_REQUIRE_PARITY(ad.to_vector(), index_add(index_select(x, 0, idx), 0, idx, 6).to_vector(), 1e-6);
  Tensor c64 = cast(x.to(Device::CUDA), DType::F64);
  CHECK(c64.to_vector() == cast(x, DType::F64).to_vector());
  Tensor f = full({1000}, 2.5, DType::F32, Device::CUDA);
  for (double v : f.to_vector()) REQUIRE(v == 2.5);
  Tensor host = zeros({6, 7});
  host.copy_(x.to(Device::CUDA));  // device -> host through copy_
  CHECK(host.to_vector() == x.to_vector());
  Tensor off = zeros({1}, DType::I64, Device::CUDA);
  advance_offset(off, 41);
  advance_offset(off, 1);
  CHECK(off.item() == 42);
}

TEST_CASE("cuda engine: skeleton conv, modulation and the fused gradient penalty match the CPU", "[cuda]") {
  SB_REQUIRE_CUDA();
  for (DType dt : {DType::F64, DType::F32}) {
    const double tol = dt == DType::F64 ? 1e-11 : 2e-5;
    Segs segs = make_segments({9, 4, 16});
    Topology t1 = chain_topology(3, 2, 5), t2 = chain_topology(2, 3, 5), head = ConvTopology::dense(1, 10, 5);
    Tensor x0 = rand_tensor({10 * segs->total}, 5, dt);
    Tensor w1 = mul(rand_tensor({15, 10, 5}, 6, dt), t1->mask(dt)), b1 = rand_tensor({15}, 7, dt);
    Tensor w2 = mul(rand_tensor({10, 15, 5}, 8, dt), t2->mask(dt)), b2 = rand_tensor({10}, 9, dt);
    Tensor w3 = rand_tensor({1, 10, 5}, 10, dt), b3 = rand_tensor({1}, 11, dt);
    Tensor gam0 = rand_tensor({10 * segs->total}, 12, dt), bet0 = rand_tensor({10 * segs->total}, 13, dt);
    auto run = [&](Device d) {
      std::vector<CriticLayer> L = {{leaf_on(w1, d), leaf_on(b1, d), t1},
                                    {leaf_on(w2, d), leaf_on(b2, d), t2},
                                    {leaf_on(w3, d), leaf_on(b3, d), head}};
      Tensor x = leaf_on(x0, d), gam = leaf_on(gam0, d), bet = leaf_on(bet0, d);
      ModulateOptions mo;
      mo.norm = kern::NormKind::Instance;
      Tensor h = modulate(skeleton_conv(skeleton_conv(x, L[0].w, L[0].b, t1, segs, 0.2), L[1].w, L[1].b, t2, segs), gam,
                          bet, segs, mo);
      Tensor y = sum(mul(h, h));
      std::vector<double> coef = {1.0, 2.0, 0.5};
      Tensor gp = critic_gradient_penalty(x.detach(), L, 0.2, segs, coef);
      Tensor loss = add(y, gp);
      auto g = grad({loss}, {x, L[0].w, L[1].w, L[2].w, L[0].b, gam, bet}, {}, false, true);
      std::vector<std::vector<double>> out = {loss.to_vector(), gp.to_vector()};
      for (auto& t : g) out.push_back(t.defined() ? t.to_vector() : std::vector<double>{});
      return out;
    };
    auto c = run(Device::CPU), u = run(Device::CUDA);
    for (size_t i = 0; i < c.size(); ++i) {
      INFO("output " << i << " dtype " << dtype_name(dt));
      SB_REQUIRE_PARITY(u[i], c[i], tol);
    }
  }
}

TEST_CASE("cuda engine: the fused contact loss, its gradient and its second order match the CPU", "[cuda]") {
  SB_REQUIRE_CUDA();
  // A 9-joint tree (root, two legs of hip, knee, ankle, toe) with contacts on the ankles and toes.
  const std::vector<int> parents = {-1, 0, 1, 2, 3, 0, 5, 6, 7};
  const std::vector<int> contacts = {3, 4, 7, 8};
  const int64_t C = 6 * (9 + 4 + 1);
  Segs segs = make_segments({1, 2, 37, 600});
  for (DType dt : {DType::F64, DType::F32}) {
    const double tol = dt == DType::F64 ? 1e-11 : 2e-5;
    Tensor f0 = rand_tensor({C * segs->total}, 21, dt);
    for (bool paper : {false, true}) {
      auto run = [&](Device d) {
        std::vector<model::KinematicSkeleton> sk;
        for (int k = 0; k < 4; ++k) {
          model::KinematicSkeleton s;
          s.parents = parents;
          s.contacts = contacts;
          s.offsets = mul(rand_tensor({9, 3}, 30 + k, dt), 0.3).to(d);
          sk.push_back(s);
        }
        const model::ContactBatch b = model::contact_batch(sk, {0.1, 0.2, 0.3, 0.4}, {-0.1, -0.2, -0.3, -0.4});
        Tensor x = leaf_on(f0, d);
        Tensor loss = model::contact_loss_batch(x, segs, b, 0.5, paper, true);
        Tensor g = grad({loss}, {x})[0];
        // A recorded backward differentiates the composite on the same device.
        Tensor gc = grad({loss}, {x}, {}, true)[0];
        Tensor gg = grad({sum(mul(gc, gc))}, {x})[0];
        return std::vector<std::vector<double>>{loss.to_vector(), g.to_vector(), gg.to_vector()};
      };
      auto c = run(Device::CPU), u = run(Device::CUDA);
      for (size_t i = 0; i < c.size(); ++i) {
        INFO("output " << i << " dtype " << dtype_name(dt) << (paper ? " paper" : " every_stage"));
        SB_REQUIRE_PARITY(u[i], c[i], tol);
      }
    }
  }
}

namespace {

model::Options small_options() {
  model::Options o = model::Options::preset("quick");
  o.set("iterations", "2");
  o.set("stages", "2");
  o.set("group_size", "1");
  o.set("critic_steps", "2");
  return o;
}

}  // namespace

TEST_CASE("cuda trainer: training on the GPU follows the CPU and repeats bit for bit", "[cuda][slow]") {
  SB_REQUIRE_CUDA();
  SB_REQUIRE_DATA(dir);
  model::Options o = small_options();
  model::Trainer cpu(test::xia_pair(dir, o, 40, 36), o, Device::CPU),
      gpu(test::xia_pair(dir, o, 40, 36), o, Device::CUDA), gpu2(test::xia_pair(dir, o, 40, 36), o, Device::CUDA);
  CHECK(test::trainer_weights(cpu) ==
        test::trainer_weights(gpu));  // the same initial weights (Philox on the CPU, then moved)
  for (int i = 0; i < 2; ++i) {
    model::StepLosses a = cpu.iterate(), b = gpu.iterate(), b2 = gpu2.iterate();
    INFO("iteration " << i << ": critic " << a.critic << " vs " << b.critic << ", rec " << a.reconstruction << " vs "
                      << b.reconstruction);
    REQUIRE(b.finite());
    // float32 on two backends: the rounding differs, then grows through Adam; a few 1e-4 after 2 iterations.
    CHECK(std::abs(a.reconstruction - b.reconstruction) <= 1e-3 * std::abs(a.reconstruction));
    CHECK(std::abs(a.gp - b.gp) <= 1e-3 * std::abs(a.gp) + 1e-6);
    CHECK(b.critic == b2.critic);
    CHECK(b.reconstruction == b2.reconstruction);
  }
  SB_REQUIRE_PARITY(test::trainer_weights(gpu), test::trainer_weights(cpu), 1e-3);
  CHECK(test::same_bits(test::trainer_weights(gpu), test::trainer_weights(gpu2)));
}

TEST_CASE("cuda trainer: a GPU model file resumes on the GPU to the same bytes", "[cuda][slow]") {
  SB_REQUIRE_CUDA();
  SB_REQUIRE_DATA(dir);
  model::Options o = small_options();
  const std::string a = temp_path("a.skb"), c = temp_path("c.skb");
  {
    model::Trainer t(test::xia_pair(dir, o, 40, 36), o, Device::CUDA);
    t.train({}, {}, {});
    model::save_model(a, t);
  }
  {
    model::Trainer t(test::xia_pair(dir, o, 40, 36), o, Device::CUDA);
    int n = 0;
    t.train({}, {}, [&] { return ++n == 4; });  // stop in group 2 after one iteration
    model::save_model(c, t);
  }
  {
    model::Trainer t(test::xia_pair(dir, model::model_options(c), 40, 36), model::model_options(c), Device::CUDA);
    model::restore_trainer(t, c);
    t.train({}, {}, {});
    model::save_model(c, t);
  }
  CHECK(bytes(a) == bytes(c));
  // The GPU-trained file is an ordinary model: it loads for inference on the CPU.
  model::Model m = model::load_model(a);
  CHECK(m.K() == 2);
  std::remove(a.c_str());
  std::remove(c.c_str());
}
