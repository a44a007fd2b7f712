#!/usr/bin/env python3
"""Compare `roadmap manifold` with scikit-learn's Isomap(n_neighbors=10) on the same images:
residual variance per dimension (bar: within 0.02), the intrinsic dimension by the same
elbow rule, Procrustes correlation of the 2-D embeddings (bar: >= 0.99), and the time of
`roadmap bake` + `roadmap manifold` against scikit-learn's fit, side by side.

    python3 scripts/compare_sklearn_isomap.py            # office head view, 4,500 images
    python3 scripts/compare_sklearn_isomap.py --set DIR --view VIEW

It installs what it needs (numpy, scipy, scikit-learn, pillow) into its own venv
(.venv, git-ignored) and builds the release `roadmap` binary. Exit status 1 when a bar fails.
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VENV = os.path.join(ROOT, ".venv")
# The elbow rule of the manifold module (src/manifold/residual.rs): the smallest d such
# that rv[d] - min(rv[d' > d]) < max(FLOOR, TOL * rv[1]).
TOL, FLOOR = 0.1, 0.005


def ensure_venv():
    py = os.path.join(VENV, "bin", "python")
    if sys.prefix != VENV:
        if not os.path.exists(py):
            subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([py, "-m", "pip", "install", "-q", "numpy", "scipy", "scikit-learn", "pillow"])
        os.execv(py, [py] + sys.argv)


def elbow(rv):
    tol = max(FLOOR, TOL * rv[0])
    for d in range(len(rv)):
        rest = rv[d + 1:]
        if not rest or rv[d] - min(rest) < tol:
            return d + 1
    return len(rv)


def main():
    ensure_venv()
    import numpy as np
    from PIL import Image
    from scipy.spatial.distance import pdist, squareform
    from sklearn.manifold import Isomap

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--set", default=os.path.join(ROOT, "assets/office/set"))
    ap.add_argument("--view", default="head")
    ap.add_argument("--max-dims", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=1,
                    help="timed runs of each side, alternating (ours, scikit-learn, ours, ...); the medians are compared")
    args = ap.parse_args()

    if not os.environ.get("NO_BUILD"):
        subprocess.check_call(["cargo", "build", "--release", "-q", "-p", "visual_roadmap_tools", "--bin", "roadmap"], cwd=ROOT)
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    exe = os.path.join(target, "release", "roadmap")
    tmp = tempfile.mkdtemp()
    rm = os.path.join(tmp, "set.roadmap.ron")

    def children_cpu():
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    def ours_run():
        c0 = children_cpu()
        t0 = time.perf_counter()
        # Isomap's graph: every k-NN pair an edge (union), weighted by the pixel L2 distance.
        # Nothing else: Isomap needs no collision masks and no semantic labels.
        bake_out = subprocess.check_output([exe, "bake", args.set, "--views", args.view, "-k", "10", "--metric", "pixels",
                                            "--edges", "union", "--weights", "image", "--masks", "off", "--no-labels",
                                            "--quiet", "-o", rm], text=True)
        t_bake = time.perf_counter() - t0
        t_graph = next((l.split()[-1] for l in bake_out.splitlines() if l.strip().startswith("k-NN graph")), "?")
        t_load = next((l.split()[-1] for l in bake_out.splitlines() if l.strip().startswith("load + represent")), "?")
        t0 = time.perf_counter()
        subprocess.check_output([exe, "manifold", rm, "--max-dims", str(args.max_dims), "--landmarks", "exact",
                                 "--json", os.path.join(tmp, "m.json"), "--embedding", os.path.join(tmp, "e.csv")], text=True)
        t_manifold = time.perf_counter() - t0
        cpu_ours.append(children_cpu() - c0)
        return t_bake, t_graph, t_load, t_manifold, json.load(open(os.path.join(tmp, "m.json")))

    cpu_ours, cpu_sk = [], []
    first = ours_run()
    ours = first[4]
    rows = [l.split(",") for l in open(os.path.join(tmp, "e.csv")).read().splitlines()[1:]]
    names = [r[0] for r in rows]
    emb = np.array([[float(x) for x in r[1:]] for r in rows])

    folder = os.path.join(args.set, "images", args.view)
    X = np.stack([np.asarray(Image.open(os.path.join(folder, n)).convert("RGB"), dtype=np.float64).ravel() for n in names])
    runs_ours, runs_sk = [first], []
    for r in range(args.repeat):
        if r > 0:
            runs_ours.append(ours_run())
        t0, c0 = time.perf_counter(), time.process_time()
        iso = Isomap(n_neighbors=10, n_components=args.max_dims).fit(X)
        runs_sk.append(time.perf_counter() - t0)
        cpu_sk.append(time.process_time() - c0)
    Y = iso.embedding_
    G = iso.dist_matrix_
    iu = np.triu_indices(len(X), 1)
    g = G[iu]

    def rv_of(E):
        res = []
        for d in range(1, args.max_dims + 1):
            e = pdist(E[:, :d])
            r = np.corrcoef(g, e)[0, 1]
            res.append(1.0 - r * r)
        return res

    rv_sk = rv_of(Y)
    rv_ours = ours["residual_variance"]

    def procrustes_corr(A, B):
        A = A - A.mean(0)
        B = B - B.mean(0)
        s = np.linalg.svd(A.T @ B, compute_uv=False)
        return s.sum() / (np.linalg.norm(A) * np.linalg.norm(B))

    pc = procrustes_corr(emb[:, :2], Y[:, :2])
    print(f"images {len(X)} x {X.shape[1]} ({args.set}, view {args.view})")
    print("| d | ours | scikit-learn | difference |")
    print("|---|---|---|---|")
    worst = 0.0
    for d in range(args.max_dims):
        diff = rv_ours[d] - rv_sk[d]
        worst = max(worst, abs(diff))
        print(f"| {d + 1} | {rv_ours[d]:.4f} | {rv_sk[d]:.4f} | {diff:+.4f} |")
    print(f"dof: ours {ours['dof']}, scikit-learn {elbow(rv_sk)} (same elbow rule)")
    print(f"Procrustes correlation of the 2-D embeddings: {pc:.4f}")
    for i, (ro, tsk) in enumerate(zip(runs_ours, runs_sk)):
        t_bake, t_graph, t_load, t_manifold, o = ro
        ts = o["times_s"]
        print(f"run {i + 1}: roadmap bake {t_bake:.2f} s (load + represent {t_load}, k-NN graph {t_graph}) + "
              f"roadmap manifold {t_manifold:.2f} s (load {ts['load']:.2f} s, geodesics {ts['geodesics']:.2f} s, "
              f"eigensolve {ts['eigensolve']:.2f} s in {o.get('eigensolve_products', '?')} products, residual {ts['residual']:.2f} s) = {t_bake + t_manifold:.2f} s; "
              f"scikit-learn fit {tsk:.2f} s; ratio {(t_bake + t_manifold) / tsk:.3f}x")
    med = lambda xs: sorted(xs)[len(xs) // 2]
    t_ours = med([r[0] + r[3] for r in runs_ours])
    t_sk = med(runs_sk)
    load = os.getloadavg()
    print(f"time (median of {len(runs_ours)}): ours {t_ours:.2f} s, scikit-learn fit {t_sk:.2f} s "
          f"(load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, {os.cpu_count()} CPUs)")
    # CPU seconds (all threads) depend less on what else runs on the machine than wall time.
    print(f"CPU time (median): ours {med(cpu_ours):.2f} s (bake + manifold processes), "
          f"scikit-learn fit {med(cpu_sk):.2f} s (all its threads); ratio {med(cpu_ours) / med(cpu_sk):.3f}x")
    ratio = t_ours / t_sk
    print(f"speed bar: ours {ratio:.3f}x scikit-learn's fit ({'PASS' if ratio <= 0.15 else 'MISS'} at <= 0.15x)")
    ok = worst <= 0.02 and pc >= 0.99 and ours["dof"] == elbow(rv_sk)
    print("PASS" if ok else "FAIL", f"(max |rv difference| {worst:.4f} <= 0.02, Procrustes {pc:.4f} >= 0.99, same dof)")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
