#!/usr/bin/env python3
"""PyTorch peer of bench/bench_iteration.cpp (issue 10): one training iteration of each stage group rebuilt
in PyTorch — the same shapes, masked skeleton convolutions (dense conv1d over reflect padding with the
mask applied to the weight, as GANimator does), SPADE modulation, linear resampling, WGAN-GP critic steps,
the generator's adversarial + foot-contact loss through forward kinematics, the L1 reconstruction step and
Adam — from the initial weights, data and noise that `bench_iteration --export DIR` wrote.

1. Check: replays each exported group's first iteration with the exported noise and penalty weights in
   eager mode on the export device, and compares every value the trainer's tap saw (per-stage penalties,
   critic losses, adversarial and contact losses, reconstruction losses, in order) with skelblend's.
   Tolerance: |peer - skelblend| <= 2e-3 |skelblend| + 1e-5 (float32, other summation orders, 5 Adam
   steps of the critic in between), for the generator's total at the size of its weighted terms (they can
   nearly cancel); the largest relative difference is printed.
2. Timing: per group, iterations with fresh noise drawn by torch (the same counts and shapes), eager on
   the GPU, the whole iteration captured as one CUDA graph on the GPU (Adam capturable), and eager on the
   CPU with --cpu-threads threads; median of --iters after --warmup. torch.compile is not timed: the
   gradient penalty differentiates a gradient (double backward), which torch.compile's AOTAutograd does
   not support.
3. A table last, beside skelblend's timings from meta.json (the same run's bench_iteration).

Usage: peer_torch_iteration.py DIR [--iters N] [--warmup W] [--cpu-threads 2] [--cpu-iters N]
                               [--modes check,gpu,graph,cpu] [--groups 0,1]
"""
import argparse
import json
import os
import statistics
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F


# ---- the exported arrays ---------------------------------------------------------------------------
def load(dirname):
    with open(os.path.join(dirname, "meta.json")) as f:
        meta = json.load(f)
    raw = np.fromfile(os.path.join(dirname, "tensors.bin"), dtype=np.uint8)
    arrays = {}
    dts = {"f32": np.float32, "f64": np.float64, "i64": np.int64}
    with open(os.path.join(dirname, "tensors.txt")) as f:
        for line in f:
            p = line.split()
            name, dt, off, nd = p[0], dts[p[1]], int(p[2]), int(p[3])
            shape = [int(x) for x in p[4:4 + nd]]
            n = int(np.prod(shape)) if shape else 1
            a = raw[off:off + n * np.dtype(dt).itemsize].view(dt).reshape(shape)
            arrays[name] = torch.from_numpy(a.copy())
    return meta, arrays


# ---- the model ----------------------------------------------------------------------------------------
class Stack:
    """A skeleton-conv stack: masked conv1d layers with reflect padding, LeakyReLU between them."""

    def __init__(self, arrays, prefix, dev, slope):
        self.w, self.b, self.m = [], [], []
        l = 0
        while f"{prefix}.l{l}.w" in arrays:
            self.w.append(arrays[f"{prefix}.l{l}.w"].to(dev).clone().requires_grad_(True))
            self.b.append(arrays[f"{prefix}.l{l}.b"].to(dev).clone().requires_grad_(True))
            self.m.append(arrays[f"{prefix}.l{l}.w.mask"].to(dev))
            l += 1
        assert l > 0, f"no layers for {prefix}"
        self.slope = slope

    def params(self):
        out = []
        for w, b in zip(self.w, self.b):
            out += [w, b]
        return out

    def __call__(self, x, head_bias=True):
        """head_bias=False: the last layer without its bias (the critic's one pass adds it separately)."""
        n = len(self.w)
        for i in range(n):
            k = self.w[i].shape[2]
            p = (k - 1) // 2
            xp = F.pad(x, (p, p), mode="reflect") if p > 0 else x
            x = F.conv1d(xp, self.w[i] * self.m[i], self.b[i] if head_bias or i + 1 < n else None)
            if i + 1 < n:
                x = F.leaky_relu(x, self.slope)
        return x


def fk_levels(parents):
    depth = [0] * len(parents)
    levels = [[0]]
    for i in range(1, len(parents)):
        depth[i] = depth[parents[i]] + 1
        while len(levels) <= depth[i]:
            levels.append([])
        levels[depth[i]].append(i)
    return levels


class Peer:
    def __init__(self, meta, arrays, dev):
        self.meta, self.dev = meta, dev
        o = meta["options"]
        self.o = o
        assert o["critic"] == "blend_code", "the peer implements critic = blend_code (no fake pool)"
        assert o["cond_type"] == "spade" and o["cond_norm"] == "none" and o["cond_position"] == "after_residual", \
            "the peer implements SPADE modulation after the residual without normalisation"
        assert o["noise"] == "per_channel" and o["rot6d"] == "rows"
        self.K, self.S, self.C = meta["K"], meta["S"], meta["C"]
        self.L = []
        for s in range(self.S):
            ls = meta["lengths"][s]
            assert all(x == ls[0] for x in ls), "the peer batches motions of equal length only"
            self.L.append(ls[0])
        n, C = self.K, self.C
        slope = meta["leaky"]
        self.G, self.D, self.gamma, self.beta = [], [], [], []
        for s in range(self.S):
            self.G.append(Stack(arrays, f"s{s + 1}.G", dev, slope))
            self.D.append(Stack(arrays, f"s{s + 1}.D", dev, slope))
            cond = meta["conditioned"][s]
            self.gamma.append(Stack(arrays, f"s{s + 1}.gamma", dev, slope) if cond else None)
            self.beta.append(Stack(arrays, f"s{s + 1}.beta", dev, slope) if cond else None)
        self.real = [arrays[f"batch.real.s{s}"].to(dev).view(n, C, self.L[s]) for s in range(self.S)]
        self.map = [arrays[f"batch.map.s{s}"].to(dev).view(n, -1, self.L[s]) if f"batch.map.s{s}" in arrays else None
                    for s in range(self.S)]
        self.zstar = arrays["batch.zstar"].to(dev).view(n, C, self.L[0])
        self.amp = [torch.tensor(meta["amplitude"][s], dtype=torch.float32, device=dev).view(n, 1, 1)
                    for s in range(self.S)]
        # FK data: offsets (n, J, 3), begins (n, 2), depth groups.
        self.parents = meta["parents"]
        self.contacts = meta["contacts"]
        self.J = len(self.parents)
        self.offsets = torch.stack([arrays[f"offsets.m{k}"] for k in range(n)]).to(dev)
        b = meta["begin"]
        self.begin = torch.tensor([[b[2 * k], b[2 * k + 1]] for k in range(n)], dtype=torch.float32, device=dev)
        self.levels = fk_levels(self.parents)
        pos = {}
        for lv in self.levels:
            for i, j in enumerate(lv):
                pos[j] = i
        self.lv_joints = [torch.tensor(lv, device=dev) for lv in self.levels]
        self.lv_parent = [torch.tensor([pos[self.parents[j]] for j in lv] if d else [0], device=dev)
                          for d, lv in enumerate(self.levels)]
        order = [0] * self.J
        at = 0
        for lv in self.levels:
            for j in lv:
                order[j] = at
                at += 1
        self.lv_order = torch.tensor(order, device=dev)
        self.noise_source = None  # None: torch.randn; else an iterator over exported noise / alpha
        self.batched_fakes = bool(meta.get("batched_fakes", False))

    # -- one recursion step and the chain --
    def stage_forward(self, s, x, z, reps=1):
        inp = x + z if z is not None else x
        h = self.G[s](inp) + x
        if self.gamma[s] is not None:
            m = self.map[s].repeat(reps, 1, 1) if reps > 1 else self.map[s]
            h = h * (1 + self.gamma[s](m)) + self.beta[s](m)
        return h

    def draw_noise(self, s, reps=1):
        if self.noise_source is not None:
            return self.noise_source("noise").view(reps * self.K, self.C, self.L[s])
        return torch.randn(reps * self.K, self.C, self.L[s], device=self.dev) * self.amp[s].repeat(reps, 1, 1)

    def draw_alpha(self):
        if self.noise_source is not None:
            return self.noise_source("alpha").view(-1)
        n = 1 if self.o["gp_alpha"] == "per_step" else self.K
        return torch.rand(n, device=self.dev)

    def chain(self, grp, reconstruction, record, reps=1):
        """reps > 1: the batch repeated reps times (the critic steps' fakes in one chain, as skelblend)."""
        first, last = grp[0], grp[-1]
        x = torch.zeros(reps * self.K, self.C, self.L[0], device=self.dev)
        outs = []
        for s in range(last + 1):
            frozen = s < first
            z = (self.zstar if s == 0 else None) if reconstruction else self.draw_noise(s, reps)
            with torch.set_grad_enabled(record and not frozen):
                out = self.stage_forward(s, x, z, reps)
            if not frozen:
                outs.append(out)
            if s < last:
                with torch.no_grad():
                    x = F.interpolate(out.detach(), size=self.L[s + 1], mode="linear", align_corners=False)
        return outs

    # -- losses --
    def contact_loss(self, f):
        """f: (n, C, L) -> per-motion mean contact loss (every_stage or paper form), averaged over motions."""
        n, _, L = f.shape
        J, nc = self.J, len(self.contacts)
        r6 = f[:, :6 * J].reshape(n, J, 6, L).permute(0, 3, 1, 2)  # (n, L, J, 6)
        xa = F.normalize(r6[..., 0:3], dim=-1, eps=1e-8)
        za = F.normalize(torch.cross(xa, r6[..., 3:6], dim=-1), dim=-1, eps=1e-8)
        ya = torch.cross(za, xa, dim=-1)
        R = torch.stack([xa, ya, za], dim=-2)  # rows of R: (n, L, J, 3, 3)
        rb = 6 * (J + nc)
        dx, hy, dz = f[:, rb], f[:, rb + 1], f[:, rb + 2]
        px = torch.cumsum(dx, 1) - dx[:, :1] + self.begin[:, 0:1]
        pz = torch.cumsum(dz, 1) - dz[:, :1] + self.begin[:, 1:2]
        root = torch.stack([px, hy, pz], dim=-1)  # (n, L, 3)
        G = R[:, :, 0:1]
        P = root.unsqueeze(2)
        by_depth = [P]
        for d in range(1, len(self.levels)):
            Gp = G.index_select(2, self.lv_parent[d])
            Pp = P.index_select(2, self.lv_parent[d])
            off = self.offsets.index_select(1, self.lv_joints[d])  # (n, nd, 3)
            P = Pp + torch.einsum("nlaij,naj->nlai", Gp, off)
            G = Gp @ R.index_select(2, self.lv_joints[d])
            by_depth.append(P)
        pos = torch.cat(by_depth, 2).index_select(2, self.lv_order)  # (n, L, J, 3)
        total = 0
        paper = self.o["contact_loss"] == "paper"
        for c in range(nc):
            pj = pos[:, :, self.contacts[c]]  # (n, L, 3)
            label = f[:, 6 * (J + c)]          # (n, L)
            v = torch.linalg.vector_norm(pj[:, 1:] - pj[:, :-1], dim=-1)
            w = torch.sigmoid(label[:, 1:]) if paper else torch.sigmoid(12.0 * (label[:, 1:] - 0.5))
            total = total + ((v * v if paper else v) * w).sum(1)
        return (total / (L * nc)).mean()

    # -- the three steps; `tap(name, value)` sees what skelblend's tap sees, in the same order --
    def critic_step(self, grp, dopt, tap, fakes=None):
        if fakes is None:
            fakes = self.chain(grp, False, False)
        lgp = self.o["lambda_gp"]
        loss = 0
        K = self.K
        for i, s in enumerate(grp):
            fake = fakes[i].detach()
            D = self.D[s]
            # One pass over the real and the fake motions, as skelblend; the head's bias, whose terms cancel,
            # enters as b * (1 - 1) so its gradient is exactly 0 (skelblend's critic_difference does the same).
            both = D(torch.cat([self.real[s], fake]), head_bias=False)
            wass = both[K:].mean() - both[:K].mean() + D.b[-1].sum() * (torch.ones((), device=fake.device) - 1)
            u = self.draw_alpha()
            alpha = u.expand(self.K).view(self.K, 1, 1)
            xt = (self.real[s] * alpha + fake * (1 - alpha)).requires_grad_(True)
            g = torch.autograd.grad(D(xt).sum(), xt, create_graph=True)[0]
            gp = ((torch.linalg.vector_norm(g, dim=1) - 1) ** 2).mean(1).sum() * (lgp / self.K)
            tap("gp", gp)
            loss = loss + wass + gp
        tap("critic_loss", loss)
        params = [p for s in grp for p in self.D[s].params()]
        grads = torch.autograd.grad(loss, params, allow_unused=True)
        for p, gr in zip(params, grads):
            p.grad = gr if gr is not None else torch.zeros_like(p)
        dopt.step()

    def gen_params(self, grp):
        p = []
        for s in grp:
            p += self.G[s].params()
            if self.gamma[s] is not None:
                p += self.gamma[s].params() + self.beta[s].params()
        return p

    def generator_step(self, grp, gopt, tap):
        outs = self.chain(grp, False, True)
        ladv, lcon = self.o["lambda_adv"], self.o["lambda_con"]
        paper = self.o["contact_loss"] == "paper"
        loss = 0
        for i, s in enumerate(grp):
            adv = -self.D[s](outs[i]).mean()
            tap("adversarial", adv)
            ls = adv * ladv
            if lcon > 0 and self.contacts and (not paper or s == self.S - 1):
                con = self.contact_loss(outs[i])
                tap("contact", con)
                ls = ls + con * lcon
            loss = loss + ls
        tap("generator_loss", loss)
        self.apply(loss, self.gen_params(grp), gopt)

    def reconstruction_step(self, grp, gopt, tap):
        outs = self.chain(grp, True, True)
        loss = 0
        for i, s in enumerate(grp):
            rec = (outs[i] - self.real[s]).abs().mean()
            tap("reconstruction", rec)
            loss = loss + rec * self.o["lambda_rec"]
        self.apply(loss, self.gen_params(grp), gopt)

    @staticmethod
    def apply(loss, params, opt):
        grads = torch.autograd.grad(loss, params, allow_unused=True)
        for p, gr in zip(params, grads):
            p.grad = gr if gr is not None else torch.zeros_like(p)
        opt.step()

    def optimizers(self, grp, capturable=False):
        o = self.o
        kw = dict(lr=o["lr"], betas=(o["beta1"], o["beta2"]), eps=o["adam_eps"])
        if capturable:
            kw["capturable"] = True
        dparams = [p for s in grp for p in self.D[s].params()]
        return torch.optim.Adam(self.gen_params(grp), **kw), torch.optim.Adam(dparams, **kw)

    def iterate(self, grp, gopt, dopt, tap=lambda n, v: None):
        steps = self.o["critic_steps"]
        if self.batched_fakes:
            # Every critic step's fakes from one chain over the batch repeated once per step (skelblend's
            # batched fakes: the generator does not change during the critic steps).
            outs = self.chain(grp, False, False, reps=steps)
            K = self.K
            for i in range(steps):
                self.critic_step(grp, dopt, tap, [o[i * K:(i + 1) * K] for o in outs])
        else:
            for _ in range(steps):
                self.critic_step(grp, dopt, tap)
        self.generator_step(grp, gopt, tap)
        self.reconstruction_step(grp, gopt, tap)


# ---- modes -------------------------------------------------------------------------------------------------
def check_group(meta, arrays, g, dev):
    names = meta["taps"][str(g)]
    grp = meta["groups"][g]
    peer = Peer(meta, arrays, dev)
    counter = {"i": 0}

    def source(kind):
        i = counter["i"]
        assert names[i] == kind, f"tap {i}: skelblend drew {names[i]}, the peer wants {kind}"
        counter["i"] += 1
        return arrays[f"g{g}.{kind}.{i}"].to(dev)

    peer.noise_source = source
    rows = []

    def tap(name, v):
        i = counter["i"]
        assert names[i] == name, f"tap {i}: skelblend computed {names[i]}, the peer computes {name}"
        counter["i"] += 1
        ref = float(arrays[f"g{g}.{name}.{i}"])
        rows.append((i, name, ref, float(v.detach())))

    gopt, dopt = peer.optimizers(grp)
    peer.iterate(grp, gopt, dopt, tap)
    assert counter["i"] == len(names), f"the peer used {counter['i']} of skelblend's {len(names)} taps"
    worst, ok = 0.0, True
    # A step's total is compared at the size of its weighted terms: the generator's adversarial and contact
    # terms can nearly cancel, and then the total's own size says nothing of the rounding it carries.
    weight = {"adversarial": meta["options"]["lambda_adv"], "contact": meta["options"]["lambda_con"]}
    terms = 0.0
    for i, name, ref, got in rows:
        d = abs(got - ref)
        scale = abs(ref)
        if name in weight:
            terms += abs(ref) * weight[name]
        elif name == "generator_loss":
            scale, terms = max(scale, terms), 0.0
        worst = max(worst, d / max(scale, 1e-12))
        if d > 2e-3 * scale + 1e-5:
            ok = False
            print(f"  group {g} tap {i} {name}: skelblend {ref:.7g} peer {got:.7g} (rel {d / max(abs(ref), 1e-12):.2e})")
    print(f"check group {g} (stages {[s + 1 for s in grp]}) on {dev}: {len(rows)} losses, largest relative "
          f"difference {worst:.2e} -> {'OK' if ok else 'MISMATCH'}")
    first = [(n, got) for _, n, _, got in rows]
    return ok, worst, first


def sync(dev):
    if dev.type == "cuda":
        torch.cuda.synchronize()


def time_eager(meta, arrays, g, dev, warmup, iters):
    peer = Peer(meta, arrays, dev)
    grp = meta["groups"][g]
    gopt, dopt = peer.optimizers(grp)
    for _ in range(warmup):
        peer.iterate(grp, gopt, dopt)
    ts = []
    for _ in range(iters):
        sync(dev)
        t0 = time.perf_counter()
        peer.iterate(grp, gopt, dopt)
        sync(dev)
        ts.append(time.perf_counter() - t0)
    return 1000 * statistics.median(ts)


def time_graph(meta, arrays, g, dev, warmup, iters):
    peer = Peer(meta, arrays, dev)
    grp = meta["groups"][g]
    gopt, dopt = peer.optimizers(grp, capturable=True)
    s = torch.cuda.Stream()
    s.wait_stream(torch.cuda.current_stream())
    with torch.cuda.stream(s):
        for _ in range(max(3, warmup)):
            peer.iterate(grp, gopt, dopt)
    torch.cuda.current_stream().wait_stream(s)
    graph = torch.cuda.CUDAGraph()
    with torch.cuda.graph(graph):
        peer.iterate(grp, gopt, dopt)
    graph.replay()
    ts = []
    for _ in range(iters):
        torch.cuda.synchronize()
        t0 = time.perf_counter()
        graph.replay()
        torch.cuda.synchronize()
        ts.append(time.perf_counter() - t0)
    return 1000 * statistics.median(ts)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--iters", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--cpu-threads", type=int, default=2)
    ap.add_argument("--cpu-iters", type=int, default=2)
    ap.add_argument("--modes", default="check,gpu,graph,cpu")
    ap.add_argument("--groups", default="")
    a = ap.parse_args()
    meta, arrays = load(a.dir)
    modes = a.modes.split(",")
    groups = [int(x) for x in a.groups.split(",")] if a.groups else list(range(len(meta["groups"])))
    torch.backends.cudnn.benchmark = True
    torch.backends.cuda.matmul.allow_tf32 = False
    torch.backends.cudnn.allow_tf32 = False
    gpu = torch.device("cuda") if torch.cuda.is_available() else None
    print(f"torch {torch.__version__}, cuDNN {torch.backends.cudnn.version()}, "
          f"GPU {torch.cuda.get_device_name(0) if gpu else 'none'}; fp32 (TF32 off)")
    export_dev = torch.device("cuda" if meta["export_device"] == "cuda" and gpu else "cpu")
    table = {}  # (group, column) -> ms
    status = 0
    for g in groups:
        if "check" in modes and str(g) in meta["taps"]:
            ok, worst, _ = check_group(meta, arrays, g, export_dev)
            table[(g, "check")] = f"{'ok' if ok else 'MISMATCH'} {worst:.1e}"
            status |= 0 if ok else 1
        if gpu is not None and "gpu" in modes:
            table[(g, "torch eager GPU")] = time_eager(meta, arrays, g, gpu, a.warmup, a.iters)
            print(f"group {g}: torch eager GPU {table[(g, 'torch eager GPU')]:.2f} ms/iteration", flush=True)
        if gpu is not None and "graph" in modes:
            try:
                table[(g, "torch CUDA graph")] = time_graph(meta, arrays, g, gpu, a.warmup, a.iters)
                print(f"group {g}: torch CUDA graph {table[(g, 'torch CUDA graph')]:.2f} ms/iteration", flush=True)
            except Exception as e:  # noqa: BLE001 - report why capture failed and go on
                table[(g, "torch CUDA graph")] = "failed"
                print(f"group {g}: CUDA graph capture failed: {type(e).__name__}: {str(e)[:300]}", flush=True)
        if "cpu" in modes:
            torch.set_num_threads(a.cpu_threads)
            c = f"torch eager CPU {a.cpu_threads}T"
            table[(g, c)] = time_eager(meta, arrays, g, torch.device("cpu"), 1, a.cpu_iters)
            print(f"group {g}: {c} {table[(g, c)]:.1f} ms/iteration", flush=True)
    for r in meta.get("results", []):
        col = f"skelblend {r['device']}" + (f" {meta['threads']}T" if r["device"] == "cpu" and meta["threads"] else "")
        table[(r["group"], col)] = r["ms"]
    cols = []
    for (_, c) in table:
        if c not in cols:
            cols.append(c)
    print("\n== one training iteration (5 critic steps with GP, 1 generator, 1 reconstruction), ms ==")
    print("| group | " + " | ".join(cols) + " |")
    print("|---|" + "---:|" * len(cols))
    for g in groups:
        cells = []
        for c in cols:
            v = table.get((g, c), "")
            cells.append(f"{v:.2f}" if isinstance(v, float) else str(v))
        stages = ",".join(str(s + 1) for s in meta["groups"][g])
        print(f"| {g} ({stages}) | " + " | ".join(cells) + " |")
    return status


if __name__ == "__main__":
    sys.exit(main())
