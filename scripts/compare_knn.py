#!/usr/bin/env python3
"""Time faiss IndexFlatL2, scikit-learn brute NearestNeighbors and our exact / approximate
k-NN builders on identical u8 image data, check our exact lists against faiss, report
recall of our approximate builder and speed ratios. Everyone gets the same thread count.

    python3 -m venv .venv && .venv/bin/pip install -r scripts/requirements.txt
    cargo build --release -p visual_roadmap_tools --bin knn_compare
    .venv/bin/python scripts/compare_knn.py --n 4500 --side 64 --k 10

Data: smooth synthetic images (two soft coloured discs at random positions on a smooth
random background, +-2 noise: a 4-DOF image manifold), or --npy FILE (n x d uint8).

Agreement rule with faiss (which works in f32 and can swap near-ties): a row agrees when
the id sets are equal, or when every faiss-only neighbour's exact integer squared distance
is within a relative 1e-5 of our k-th exact squared distance (a float near-tie).
"""
import argparse
import json
import os
import subprocess
import sys
import time

THREADS_DEFAULT = 2


def parse():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=4500)
    p.add_argument("--side", type=int, default=64, help="image side; dim = side*side*3")
    p.add_argument("--npy", help="use this n x d uint8 .npy instead of synthetic images")
    p.add_argument("--k", type=int, default=10)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--threads", type=int, default=THREADS_DEFAULT)
    p.add_argument("--bin", default="target/release/knn_compare")
    p.add_argument("--skip-faiss", action="store_true")
    p.add_argument("--skip-sklearn", action="store_true")
    p.add_argument("--coarse-dim", type=int, default=64)
    p.add_argument("--candidates", type=int)
    p.add_argument("--group", type=int)
    p.add_argument("--workdir", default="/tmp/knn_compare")
    return p.parse_args()


args = parse()
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "RAYON_NUM_THREADS"):
    os.environ[var] = str(args.threads)
import numpy as np  # noqa: E402  (after the thread settings)


def synthetic(n, side, seed):
    """Two soft discs (random centres, fixed colours) over a smooth background, +-2 noise."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:side, 0:side].astype(np.float32)
    bg = np.zeros((side, side, 3), np.float32)
    for _ in range(6):
        fx, fy, ph = rng.uniform(0.5, 3.0), rng.uniform(0.5, 3.0), rng.uniform(0, 6.28)
        amp = rng.uniform(10, 30, size=3).astype(np.float32)
        bg += np.sin(2 * np.pi * (fx * xx + fy * yy) / side + ph)[..., None] * amp
    bg += 110
    colours = np.array([[120, 60, -80], [-70, 90, 100]], np.float32)
    sigma2 = 2 * (side / 10.0) ** 2
    out = np.empty((n, side * side * 3), np.uint8)
    for s in range(0, n, 512):
        e = min(n, s + 512)
        c = rng.uniform(0, side, size=(e - s, 2, 2)).astype(np.float32)
        img = np.broadcast_to(bg, (e - s, side, side, 3)).copy()
        for b in range(2):
            r2 = (xx[None] - c[:, b, 0, None, None]) ** 2 + (yy[None] - c[:, b, 1, None, None]) ** 2
            img += np.exp(-r2 / sigma2)[..., None] * colours[b]
        img += rng.uniform(-2, 2, size=img.shape).astype(np.float32)
        out[s:e] = np.clip(img, 0, 255).reshape(e - s, -1).astype(np.uint8)
    return out


def drop_self(ids, k):
    """Neighbour lists of k+1 that may contain i itself -> k others, in order."""
    n = ids.shape[0]
    res = np.empty((n, k), np.int64)
    for i in range(n):
        row = [j for j in ids[i] if j != i]
        res[i] = row[:k]
    return res


def sq_dists(X, i, js):
    a = X[i].astype(np.int64)
    b = X[js].astype(np.int64)
    return ((b - a) ** 2).sum(axis=1)


def agreement(X, ours, theirs):
    same = tie = bad = 0
    for i in range(ours.shape[0]):
        so, st = set(ours[i].tolist()), set(theirs[i].tolist())
        if so == st:
            same += 1
            continue
        kth = sq_dists(X, i, ours[i][-1:])[0]
        extra = sq_dists(X, i, np.array(sorted(st - so)))
        if np.all(extra <= kth * (1 + 1e-5)):
            tie += 1
        else:
            bad += 1
    return same, tie, bad


def main():
    os.makedirs(args.workdir, exist_ok=True)
    if args.npy:
        X = np.ascontiguousarray(np.load(args.npy))
        path = args.npy
        assert X.dtype == np.uint8 and X.ndim == 2, "need an n x d uint8 array"
    else:
        path = os.path.join(args.workdir, f"smooth_{args.n}_{args.side}_{args.seed}.npy")
        if os.path.exists(path):
            X = np.load(path)
        else:
            X = synthetic(args.n, args.side, args.seed)
            np.save(path, X)
    n, d = X.shape
    k = args.k
    print(f"data: {n} x {d} uint8 ({path}); k = {k}; {args.threads} threads for everyone "
          f"(OMP/OPENBLAS/MKL/RAYON_NUM_THREADS, faiss.omp_set_num_threads)")
    times = {}
    faiss_ids = None
    if not args.skip_faiss:
        import faiss
        faiss.omp_set_num_threads(args.threads)
        Xf = X.astype(np.float32)
        t = time.perf_counter()
        index = faiss.IndexFlatL2(d)
        index.add(Xf)
        _, I = index.search(Xf, k + 1)
        times["faiss IndexFlatL2"] = time.perf_counter() - t
        faiss_ids = drop_self(I, k)
        del Xf, index
    if not args.skip_sklearn:
        from sklearn.neighbors import NearestNeighbors
        Xf = X.astype(np.float32)
        t = time.perf_counter()
        nn = NearestNeighbors(n_neighbors=k + 1, algorithm="brute").fit(Xf)
        _, I = nn.kneighbors(Xf)
        times["sklearn brute"] = time.perf_counter() - t
        if faiss_ids is None:
            faiss_ids = drop_self(I, k)
        del Xf
    prefix = os.path.join(args.workdir, "ours")
    cmd = [args.bin, "--data", path, "--k", str(k), "--mode", "both", "--out", prefix,
           "--coarse-dim", str(args.coarse_dim)]
    if args.candidates:
        cmd += ["--candidates", str(args.candidates)]
    if args.group:
        cmd += ["--group", str(args.group)]
    res = subprocess.run(cmd, capture_output=True, text=True)
    sys.stderr.write(res.stderr)
    if res.returncode != 0:
        sys.exit(f"{args.bin} failed")
    rows = [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]
    ex = next(r for r in rows if r["builder"] == "exact")
    ap = next(r for r in rows if r["builder"] == "approx")
    times["ours exact"] = ex["secs"]
    times["ours approximate"] = ap["secs"]
    ours = np.fromfile(prefix + "_exact.u32", dtype="<u4").reshape(n, k).astype(np.int64)
    if faiss_ids is not None:
        same, tie, bad = agreement(X, ours, faiss_ids)
        print(f"our exact vs {'faiss' if not args.skip_faiss else 'sklearn'}: {same} rows identical sets, "
              f"{tie} rows differ only by float near-ties, {bad} rows disagree")
    print(f"our approximate: recall@{k} = {ap['recall']} (worst row {ap['worst']}), coarse dim "
          f"{ap['coarse_dim']}, candidates {ap['candidates']}, group {ap['group']}, "
          f"projection {ap['projection_secs']:.2f} s of {ap['secs']:.2f} s")
    base = times.get("faiss IndexFlatL2")
    for name, s in times.items():
        ratio = f"  ({base / s:.2f}x faiss speed)" if base else ""
        print(f"  {name:20s} {s:8.2f} s{ratio}")


main()
