#!/usr/bin/env python3
"""PyTorch (cuDNN) speed peer of bench/bench_cuda_skeleton_conv.cpp.

PyTorch is used here as a speed peer only; skelblend never depends on it.

Reads the problem that the C++ bench wrote (--geometry PATH: neighbour lists and channels per entity
of every layer, ksize, frames, batches; see bench_cuda_skeleton_conv.cpp), builds each layer's dense
masked weight (Cout, Cin, ksize) from the neighbour lists, and times on the GPU, with a torch.cuda.Event
pair around each call (warm-up, then the median and minimum of --reps calls), the cuDNN equivalents of
the four skelblend kernels on the same shapes:

  forward          leaky_relu(conv1d(F.pad(x, (2, 2), 'reflect'), w, b), 0.2)
  backward_data    torch.nn.grad.conv1d_input on the padded shape, then the reflect-pad adjoint
                   (aten.reflection_pad1d_backward): gx w.r.t. the unpadded x, as skelblend's kernel
  backward_weight  F.pad, torch.nn.grad.conv1d_weight, times the mask (skelblend writes exact zeros
                   outside it), and gb = gy summed over batch and frames
  double_backward  gw += mask * conv1d_weight(pad(eps_in), delta); eps_out = phi'(u) * conv1d(pad(eps_in), w)

in float32 with TF32 off (torch.backends.cudnn.allow_tf32 = torch.backends.cuda.matmul.allow_tf32 =
False: like for like with skelblend's float32 kernels) and, as a second column, with TF32 allowed.
GFLOP/s are masked-effective (2 x masked weights x frames x batch / time, the double backward counts two
convs) as in docs/performance.md, so the columns compare how fast the same layer result arrives.
When the geometry file also holds the C++ bench's results, their times and the ratios
(cuDNN ms / skelblend ms: above 1 means skelblend is faster) are printed beside.

Parity: before timing, each op is evaluated once on the first batch size and compared with an
independent float64 CPU evaluation (explicit reflect indices, unfold and einsum); the data and weight
gradients are also compared with torch.autograd.grad of the conv output w.r.t. x and w.

Usage: python3 peer_torch_skeleton_conv.py [--geometry PATH] [--reps R] [--warmup W] [--batches 2,8]
                                           [--budget-ms MS] [--no-parity] [--no-cudnn-benchmark]
Without --geometry it looks for skeleton_conv_geometry.json next to this script, then in the current
folder, and otherwise builds the SPEC Mixamo problem itself (the same rules as the C++ bench).
--device cpu runs the script on the CPU with wall-clock timing: a smoke test of the script, not a peer.
"""
import argparse
import json
import math
import os
import sys
import time

GEOMETRY_NAME = "skeleton_conv_geometry.json"
KERNELS = ("forward", "backward_data", "backward_weight", "double_backward")
MODES = (("fp32", False), ("tf32", True))  # (column, TF32 allowed)


# ---- the problem -------------------------------------------------------------------------------------

def mixamo_neighbours():
    """The SPEC §3 Mixamo neighbour lists (29 entities, sum |N| = 167), as bench_cuda_skeleton_conv.cpp."""
    parents = [-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 13, 16, 17, 18, 13, 20, 21, 22]
    contact_joints = [5, 10, 4, 9]
    J, nc = len(parents), len(contact_joints)
    E = J + nc + 1
    adj = [[] for _ in range(J)]
    for j in range(1, J):
        adj[j].append(parents[j])
        adj[parents[j]].append(j)
    N = [set() for _ in range(E)]
    for x in range(J):
        dist = [-1] * J
        dist[x] = 0
        queue = [x]
        q = 0
        while q < len(queue):
            for y in adj[queue[q]]:
                if dist[y] < 0:
                    dist[y] = dist[queue[q]] + 1
                    queue.append(y)
            q += 1
        N[x] = {j for j in range(J) if dist[j] <= 2}
    for c in range(nc):
        N[contact_joints[c]].add(J + c)
        N[J + c] = set(N[contact_joints[c]])
    r = E - 1
    Sr = set(N[0]) | {J + c for c in range(nc)}
    for x in Sr:
        N[x].add(r)
    N[r] = Sr | {r}
    return [sorted(n) for n in N]


def builtin_geometry():
    nbrs = mixamo_neighbours()
    E = len(nbrs)
    ptr = [0]
    idx = []
    for row in nbrs:
        idx += row
        ptr.append(len(idx))
    if E != 29 or len(idx) != 167:
        raise SystemExit("peer_torch_skeleton_conv: expected 29 entities and sum |N| = 167, got %d and %d" % (E, len(idx)))
    K = 5
    layers = []
    for name, cin_per, cout_per, head in (("174->145", 6, 5, False), ("145->261", 5, 9, False),
                                          ("261->261", 9, 9, False), ("261->174", 9, 6, False),
                                          ("261->1 D", 9, 1, True)):
        if head:
            L = dict(name=name, head=True, entities_out=1, entities_in=1, cout_per=cout_per, cin_per=cin_per * E,
                     nbr_ptr=[0, 1], nbr_idx=[0])
        else:
            L = dict(name=name, head=False, entities_out=E, entities_in=E, cout_per=cout_per, cin_per=cin_per,
                     nbr_ptr=list(ptr), nbr_idx=list(idx))
        L["cout"] = L["entities_out"] * L["cout_per"]
        L["cin"] = L["entities_in"] * L["cin_per"]
        L["masked_weights"] = len(L["nbr_idx"]) * L["cout_per"] * L["cin_per"] * K
        layers.append(L)
    return dict(format="skelblend-skeleton-conv-bench/1", source="peer_torch_skeleton_conv.py (built in)",
                entities=E, neighbours=nbrs, ksize=K, padding="reflect", leaky_slope=0.2, frames=360,
                batches=[2, 8], layers=layers)


def validate(geo):
    K = int(geo["ksize"])
    if K < 1 or K % 2 == 0:
        raise ValueError("ksize must be odd and >= 1, got %d" % K)
    if int(geo["frames"]) < (K - 1) // 2 + 1:
        raise ValueError("frames %d too short for reflect padding of ksize %d" % (geo["frames"], K))
    for L in geo["layers"]:
        eo, ei = L["entities_out"], L["entities_in"]
        ptr, idx = L["nbr_ptr"], L["nbr_idx"]
        if len(ptr) != eo + 1 or ptr[0] != 0 or ptr[-1] != len(idx):
            raise ValueError("layer %s: nbr_ptr does not fit %d output entities and %d entries" % (L["name"], eo, len(idx)))
        if any(j < 0 or j >= ei for j in idx):
            raise ValueError("layer %s: neighbour id outside [0, %d)" % (L["name"], ei))
        if L.get("cout", eo * L["cout_per"]) != eo * L["cout_per"] or L.get("cin", ei * L["cin_per"]) != ei * L["cin_per"]:
            raise ValueError("layer %s: cout/cin disagree with entities x channels per entity" % L["name"])
        L["cout"], L["cin"] = eo * L["cout_per"], ei * L["cin_per"]
        L["masked_weights"] = len(idx) * L["cout_per"] * L["cin_per"] * K
    return geo


def load_geometry(path_arg):
    """(geometry, where it came from)."""
    if path_arg:
        if not os.path.isfile(path_arg):
            raise SystemExit("peer_torch_skeleton_conv: no geometry file %s (bench_cuda_skeleton_conv --geometry "
                             "PATH writes it)" % path_arg)
        cands = [path_arg]
    else:
        here = os.path.dirname(os.path.abspath(__file__))
        cands = [p for p in (os.path.join(here, GEOMETRY_NAME), os.path.join(os.getcwd(), GEOMETRY_NAME))
                 if os.path.isfile(p)]
    for p in cands:
        with open(p) as f:
            return validate(json.load(f)), p
    return validate(builtin_geometry()), None


# ---- the ops -------------------------------------------------------------------------------------------

class Ops:
    """The cuDNN equivalents of the four skelblend kernels for one layer (w already masked)."""

    def __init__(self, torch, w, b, mask, K, slope):
        import torch.nn.functional as F
        self.torch, self.F = torch, F
        self.w, self.b, self.mask = w, b, mask
        self.p = (K - 1) // 2
        self.slope = slope
        self.wshape = tuple(w.shape)
        self.pad_adjoint = self._pick_pad_adjoint()

    def pad(self, x):
        return self.F.pad(x, (self.p, self.p), mode="reflect") if self.p else x

    def _pad_adjoint_manual(self, gxp, x):
        p = self.p
        if p == 0:
            return gxp
        T = gxp.shape[-1] - 2 * p
        gx = gxp[..., p:p + T].clone()
        gx[..., 1:p + 1] += gxp[..., :p].flip(-1)
        gx[..., T - 1 - p:T - 1] += gxp[..., T + p:].flip(-1)
        return gx

    def _pad_adjoint_aten(self, gxp, x):
        return self.torch.ops.aten.reflection_pad1d_backward(gxp, x, [self.p, self.p])

    def _pick_pad_adjoint(self):
        """aten's reflection_pad1d_backward (one kernel) where it exists and agrees with the manual adjoint."""
        if self.p == 0:
            return lambda gxp, x: gxp
        torch = self.torch
        try:
            x = torch.zeros(2, 3, 4 * self.p + 3, dtype=self.w.dtype, device=self.w.device)
            gxp = torch.randn(2, 3, x.shape[-1] + 2 * self.p, dtype=self.w.dtype, device=self.w.device)
            a = self._pad_adjoint_aten(gxp, x)
            m = self._pad_adjoint_manual(gxp, x)
            if a.shape == m.shape and float((a - m).abs().max()) <= 1e-5 * float(m.abs().max()):
                return self._pad_adjoint_aten
        except Exception:  # noqa: BLE001 (an older or newer aten without the op)
            pass
        return self._pad_adjoint_manual

    def forward(self, x):
        return self.F.leaky_relu(self.F.conv1d(self.pad(x), self.w, self.b), self.slope)

    def backward_data(self, gy, x):
        B, C, T = x.shape
        gxp = self.torch.nn.grad.conv1d_input((B, C, T + 2 * self.p), self.w, gy)
        return self.pad_adjoint(gxp, x)

    def backward_weight(self, x, gy):
        gw = self.torch.nn.grad.conv1d_weight(self.pad(x), self.wshape, gy).mul_(self.mask)
        gb = gy.sum(dim=(0, 2))
        return gw, gb

    def double_backward(self, eps_in, delta, u, gw):
        xp = self.pad(eps_in)
        gw.add_(self.torch.nn.grad.conv1d_weight(xp, self.wshape, delta).mul_(self.mask))
        e = self.F.conv1d(xp, self.w)
        return self.torch.where(u > 0, e, e * self.slope)


def dense_mask(torch, L, K):
    m = torch.zeros(L["cout"], L["cin"], K, dtype=torch.float64)
    cop, cip, ptr, idx = L["cout_per"], L["cin_per"], L["nbr_ptr"], L["nbr_idx"]
    for e in range(L["entities_out"]):
        for q in range(ptr[e], ptr[e + 1]):
            j = idx[q]
            m[e * cop:(e + 1) * cop, j * cip:(j + 1) * cip, :] = 1
    if int(m.sum()) != L["masked_weights"]:
        raise ValueError("layer %s: mask holds %d weights, expected %d (repeated neighbours?)"
                         % (L["name"], int(m.sum()), L["masked_weights"]))
    return m


def random_nonzero(torch, shape, gen):
    """Uniform in [-1, -0.1] u [0.1, 1] (float64, CPU): no zeros, as in the C++ bench."""
    mag = torch.rand(shape, generator=gen, dtype=torch.float64) * 0.9 + 0.1
    sign = torch.randint(0, 2, shape, generator=gen, dtype=torch.int64) * 2 - 1
    return mag * sign


class Inputs:
    """One layer's inputs at one batch size: float64 CPU masters, float32 copies on the device."""

    def __init__(self, torch, L, K, B, T, seed, device):
        gen = torch.Generator().manual_seed(seed)
        self.mask64 = dense_mask(torch, L, K)
        self.x64 = random_nonzero(torch, (B, L["cin"], T), gen)       # also eps_in of the double backward
        self.gy64 = random_nonzero(torch, (B, L["cout"], T), gen)     # also its delta
        self.u64 = random_nonzero(torch, (B, L["cout"], T), gen)      # saved pre-activation
        self.w64 = random_nonzero(torch, (L["cout"], L["cin"], K), gen) * self.mask64
        self.b64 = random_nonzero(torch, (L["cout"],), gen)
        f32 = dict(dtype=torch.float32, device=device)
        self.x, self.gy, self.u = self.x64.to(**f32), self.gy64.to(**f32), self.u64.to(**f32)
        self.w, self.b, self.mask = self.w64.to(**f32), self.b64.to(**f32), self.mask64.to(**f32)
        self.gw = torch.zeros_like(self.w)


# ---- parity ----------------------------------------------------------------------------------------------

def reference64(torch, inp, K, slope):
    """Independent float64 CPU evaluation of the four kernels: explicit reflect indices, unfold, einsum."""
    x, gy, u, w, b, mask = inp.x64, inp.gy64, inp.u64, inp.w64, inp.b64, inp.mask64
    B, Cin, T = x.shape
    p = (K - 1) // 2
    src = []
    for t in range(-p, T + p):
        src.append(-t if t < 0 else (2 * (T - 1) - t if t >= T else t))
    src = torch.tensor(src, dtype=torch.int64)
    cols = x[..., src].unfold(2, K, 1)  # (B, Cin, T, K): cols[b, i, t, k] = P(x)[b, i, t + k]
    lin = torch.einsum("oik,bitk->bot", w, cols)
    fwd = lin + b[None, :, None]
    fwd = torch.where(fwd > 0, fwd, fwd * slope)
    g = torch.einsum("oik,bot->bitk", w, gy)  # contribution to padded frame t + k
    gxp = torch.zeros(B, Cin, T + 2 * p, dtype=torch.float64)
    for k in range(K):
        gxp[..., k:k + T] += g[..., k]
    gx = torch.zeros(B, Cin, T, dtype=torch.float64).index_add_(2, src, gxp)
    gw = torch.einsum("bot,bitk->oik", gy, cols) * mask
    gb = gy.sum(dim=(0, 2))
    eps_out = torch.where(u > 0, lin, lin * slope)  # eps_in = x, delta = gy: the same convs, no bias
    return dict(forward=[fwd], backward_data=[gx], backward_weight=[gw, gb], double_backward=[gw, eps_out])


def rel_err(torch, got, ref):
    got = got.detach().to("cpu", torch.float64)
    if not bool(torch.isfinite(got).all()):
        return math.inf
    den = float(ref.abs().max())
    num = float((got - ref).abs().max())
    return num / den if den > 0 else num


def run_once(torch, ops, inp, which):
    if which == "forward":
        return [ops.forward(inp.x)]
    if which == "backward_data":
        return [ops.backward_data(inp.gy, inp.x)]
    if which == "backward_weight":
        return list(ops.backward_weight(inp.x, inp.gy))
    gw = torch.zeros_like(inp.w)
    eps_out = ops.double_backward(inp.x, inp.gy, inp.u, gw)
    return [gw, eps_out]


def set_tf32(torch, allowed):
    torch.backends.cudnn.allow_tf32 = allowed
    torch.backends.cuda.matmul.allow_tf32 = allowed


def parity(torch, geo, B, device, slope):
    K, T = int(geo["ksize"]), int(geo["frames"])
    print("### parity at batch %d: max|peer - float64 CPU| / max|float64 CPU|\n" % B)
    print("| layer | " + " | ".join("%s fp32" % k for k in KERNELS) + " | " + " | ".join("%s TF32" % k for k in KERNELS)
          + " | nn.grad vs autograd (data, weight) |")
    print("|---|" + "---:|" * (2 * len(KERNELS) + 1))
    worst = 0.0
    for li, L in enumerate(geo["layers"]):
        inp = Inputs(torch, L, K, B, T, 7000 + li, device)
        ref = reference64(torch, inp, K, slope)
        cells = []
        for _, tf32 in MODES:
            if device != "cpu":
                set_tf32(torch, tf32)
            ops = Ops(torch, inp.w, inp.b, inp.mask, K, slope)
            for which in KERNELS:
                out = run_once(torch, ops, inp, which)
                e = max(rel_err(torch, o, r) for o, r in zip(out, ref[which]))
                if not tf32:
                    worst = max(worst, e)
                cells.append("%.1e" % e)
        # The backward ops against autograd of the conv output w.r.t. x and w (fp32, TF32 off).
        if device != "cpu":
            set_tf32(torch, False)
        ops = Ops(torch, inp.w, inp.b, inp.mask, K, slope)
        xr = inp.x.clone().requires_grad_(True)
        wr = inp.w.clone().requires_grad_(True)
        lin = ops.F.conv1d(ops.pad(xr), wr, inp.b)
        gx_ag, gw_ag = torch.autograd.grad(lin, (xr, wr), inp.gy)
        gx = ops.backward_data(inp.gy, inp.x)
        gw, _ = ops.backward_weight(inp.x, inp.gy)
        ed = rel_err(torch, gx, gx_ag.detach().to("cpu", torch.float64))
        ew = rel_err(torch, gw, (gw_ag * inp.mask).detach().to("cpu", torch.float64))
        cells.append("%.1e, %.1e" % (ed, ew))
        print("| %s | %s |" % (L["name"], " | ".join(cells)))
        sys.stdout.flush()
    print("\nworst fp32 (TF32 off) relative error: %.1e%s\n"
          % (worst, "" if worst <= 1e-4 else "  <- above 1e-4: check the peer before quoting its times"))
    return worst


# ---- timing ------------------------------------------------------------------------------------------------

class Timer:
    """torch.cuda.Event pairs on the current stream (or wall clock for --device cpu)."""

    def __init__(self, torch, device):
        self.torch, self.cuda = torch, device != "cpu"

    def sync(self):
        if self.cuda:
            self.torch.cuda.synchronize()

    def measure(self, fn, warmup, reps, budget_ms):
        """Warm-up, one call to size the run (at most budget_ms of timed calls, at least 3), then one pair per
        call enqueued back to back, one synchronisation. (upper median sorted[n // 2], min, n), as the C++ bench."""
        for _ in range(warmup):
            fn()
        self.sync()
        est = self._run(fn, 1)[0]
        n = reps if est <= 0 else int(min(reps, max(3, budget_ms / est)))
        n = max(n, 1)
        ms = sorted(self._run(fn, n))
        return ms[len(ms) // 2], ms[0], n

    def _run(self, fn, n):
        if not self.cuda:
            out = []
            for _ in range(n):
                t0 = time.perf_counter()
                fn()
                out.append((time.perf_counter() - t0) * 1e3)
            return out
        E = self.torch.cuda.Event
        pairs = [(E(enable_timing=True), E(enable_timing=True)) for _ in range(n)]
        for a, b in pairs:
            a.record()
            fn()
            b.record()
        pairs[-1][1].synchronize()
        return [a.elapsed_time(b) for a, b in pairs]


def kernel_fn(ops, inp, which):
    if which == "forward":
        return lambda: ops.forward(inp.x)
    if which == "backward_data":
        return lambda: ops.backward_data(inp.gy, inp.x)
    if which == "backward_weight":
        return lambda: ops.backward_weight(inp.x, inp.gy)
    return lambda: ops.double_backward(inp.x, inp.gy, inp.u, inp.gw)


def fmt_ms(v):
    return "%.4f" % v if v is not None and math.isfinite(v) else "-"


def fmt_rate(flop, ms):
    return "%.1f" % (flop / (ms * 1e6)) if ms is not None and math.isfinite(ms) and ms > 0 else "-"


def fmt_ratio(a, b):
    return "%.2f" % (a / b) if a is not None and b is not None and math.isfinite(a) and math.isfinite(b) and b > 0 else "-"


def main():
    ap = argparse.ArgumentParser(description="PyTorch/cuDNN peer of bench_cuda_skeleton_conv")
    ap.add_argument("--geometry", default=None, help="the JSON written by bench_cuda_skeleton_conv --geometry PATH")
    ap.add_argument("--reps", type=int, default=51)
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--batches", default=None, help="comma-separated batch sizes (default: the geometry's)")
    ap.add_argument("--budget-ms", type=float, default=300.0, help="timed calls per measurement, at most")
    ap.add_argument("--no-parity", action="store_true")
    ap.add_argument("--no-cudnn-benchmark", action="store_true", help="use cuDNN's heuristic instead of its search")
    ap.add_argument("--device", default="cuda", choices=("cuda", "cpu"), help="cpu: a smoke test of this script only")
    args = ap.parse_args()
    t_start = time.time()
    geo, src = load_geometry(args.geometry)  # before torch: a wrong path fails at once

    try:
        import torch
    except ImportError:
        print("peer_torch_skeleton_conv: PyTorch is not installed; nothing timed")
        return 0
    device = args.device
    if device == "cuda" and not torch.cuda.is_available():
        print("peer_torch_skeleton_conv: no CUDA device visible to PyTorch %s; nothing timed" % torch.__version__)
        return 0

    K, T = int(geo["ksize"]), int(geo["frames"])
    slope = float(geo.get("leaky_slope", 0.2))
    batches = [int(b) for b in args.batches.split(",")] if args.batches else [int(b) for b in geo["batches"]]
    ours = {}
    for r in geo.get("results", []) or []:
        if r.get("ms") is not None:
            ours[(r["layer"], r["kernel"], int(r["batch"]))] = float(r["ms"])

    print("## PyTorch peer of the skeleton_conv kernels (peer_torch_skeleton_conv.py)\n")
    if device == "cuda":
        torch.backends.cudnn.benchmark = not args.no_cudnn_benchmark
        props = torch.cuda.get_device_properties(0)
        print("device: %s (%d SMs); torch %s, CUDA %s, cuDNN %s; cudnn.benchmark %s"
              % (torch.cuda.get_device_name(0), props.multi_processor_count, torch.__version__, torch.version.cuda,
                 torch.backends.cudnn.version(), torch.backends.cudnn.benchmark))
    else:
        print("device: CPU (smoke test: wall-clock times, not a peer); torch %s" % torch.__version__)
    print("geometry: %s" % (src or "built in (no %s found; run bench_cuda_skeleton_conv first to share its problem)"
                            % GEOMETRY_NAME))
    nbr_total = sum(len(n) for n in geo.get("neighbours", [])) or None
    print("%s entities%s; ksize %d, reflect padding; T = %d; batches %s; layers %s"
          % (geo.get("entities", "?"), ", sum |N| = %d" % nbr_total if nbr_total else "", K, T,
             " ".join(map(str, batches)), ", ".join(L["name"] for L in geo["layers"])))
    print("float32; %s per call, %d warm-up calls, median (and min) of up to %d calls (at most %.0f ms of timed "
          "calls each)" % ("torch.cuda.Event pair" if device == "cuda" else "wall clock", args.warmup, args.reps,
                           args.budget_ms))
    print("GFLOP/s are masked-effective: 2 x masked weights x frames x batch / time (double_backward counts two convs)")
    if ours:
        print("skelblend: %s (from the geometry file); x = cuDNN ms / skelblend ms (above 1: skelblend faster)"
              % geo.get("device", "?"))
    print()

    if not args.no_parity:
        parity(torch, geo, batches[0], device, slope)

    timer = Timer(torch, device)
    head = ["layer", "kernel", "batch", "MFLOP masked", "cuDNN fp32 ms", "GFLOP/s", "cuDNN TF32 ms", "GFLOP/s"]
    if ours:
        head += ["skelblend ms", "GFLOP/s", "x vs fp32", "x vs TF32"]
    print("### timings\n")
    print("| " + " | ".join(head) + " |")
    print("|---|---|" + "---:|" * (len(head) - 2))
    sys.stdout.flush()
    rows = []
    for B in batches:
        for li, L in enumerate(geo["layers"]):
            fm = 2.0 * L["masked_weights"] * T * B
            res = {}
            try:
                inp = Inputs(torch, L, K, B, T, 1000 * B + li, device)
                for mode, tf32 in MODES:
                    if device != "cpu":
                        set_tf32(torch, tf32)
                    ops = Ops(torch, inp.w, inp.b, inp.mask, K, slope)
                    for which in KERNELS:
                        inp.gw.zero_()
                        res[(which, mode)] = timer.measure(kernel_fn(ops, inp, which), args.warmup, args.reps,
                                                           args.budget_ms)
                del inp
            except Exception as e:  # noqa: BLE001 (report the layer and go on)
                print("| %s | error: %s |" % (L["name"], str(e).splitlines()[0][:160] if str(e) else type(e).__name__))
            for which in KERNELS:
                flop = fm * (2.0 if which == "double_backward" else 1.0)
                t32 = res.get((which, "fp32"), (None,))[0]
                ttf = res.get((which, "tf32"), (None,))[0]
                cells = [L["name"], which, str(B), "%.1f" % (flop / 1e6), fmt_ms(t32), fmt_rate(flop, t32),
                         fmt_ms(ttf), fmt_rate(flop, ttf)]
                mine = ours.get((L["name"], which, B))
                if ours:
                    cells += [fmt_ms(mine), fmt_rate(flop, mine), fmt_ratio(t32, mine), fmt_ratio(ttf, mine)]
                rows.append(dict(layer=L["name"], kernel=which, batch=B, flop=flop, fp32=t32, tf32=ttf, ours=mine))
                print("| " + " | ".join(cells) + " |")
            sys.stdout.flush()

    # Totals per kernel over the layers, per batch size.
    print("\n| batch | kernel (all %d layers) | cuDNN fp32 ms | GFLOP/s | cuDNN TF32 ms | GFLOP/s%s |"
          % (len(geo["layers"]), " | skelblend ms | GFLOP/s | x vs fp32 | x vs TF32" if ours else ""))
    print("|---:|---|" + "---:|" * (8 if ours else 4))
    for B in batches:
        for which in KERNELS:
            sel = [r for r in rows if r["batch"] == B and r["kernel"] == which]
            flop = sum(r["flop"] for r in sel)

            def total(key):
                v = [r[key] for r in sel]
                return sum(v) if v and all(x is not None for x in v) else None

            t32, ttf, mine = total("fp32"), total("tf32"), total("ours")
            cells = [str(B), which, fmt_ms(t32), fmt_rate(flop, t32), fmt_ms(ttf), fmt_rate(flop, ttf)]
            if ours:
                cells += [fmt_ms(mine), fmt_rate(flop, mine), fmt_ratio(t32, mine), fmt_ratio(ttf, mine)]
            print("| " + " | ".join(cells) + " |")
    print("\npeer_torch_skeleton_conv: %.1f s" % (time.time() - t_start))
    return 0


if __name__ == "__main__":
    sys.exit(main())
