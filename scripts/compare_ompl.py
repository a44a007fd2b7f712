#!/usr/bin/env python3
"""Our roadmap planner beside OMPL 2.0.1 (PRM, RRTConnect) on the rendered arm.

    python3 scripts/compare_ompl.py --split dev --roadmap target/release/roadmap
    python3 scripts/compare_ompl.py --split heldout ...     # once, untuned

For each split (scripts/realistic_arm/splits.json; `heldout` is never tuned on) the image set
is generated (scripts/realistic_arm.py, deterministic) and baked once with
`roadmap bake <set> -k 10` (defaults). For every scene: `--pairs` random query pairs whose
start and goal are physically free (the exact pybullet checker: floor, self, obstacles), the
"hard" ones those whose straight joint segment is blocked; our side is one
`roadmap plan <roadmap> --obstacles <set>/scenes/<scene> --queries pairs.csv` process per
scene (JSON lines), OMPL's PRM (a 1 s roadmap per scene, then the queries) and RRTConnect
with the true checker, same pairs. Every path (ours from the start pose through the path's
node poses to the goal pose; OMPL's raw and simplified) is checked against the exact geometry
at 1-degree steps, joints interpolated straight within their limits (no wrap).

Reported per planner: found, valid/found, found-and-valid (all / hard), median joint-space
length (radians, Euclidean per segment) over the best valid path of the pair (the shortest of
OMPL's simplified paths and ours), query time. Writes <work>/<split>-results.json and prints a
Markdown table.
"""

import argparse
import csv
import datetime
import json
import math
import os
import statistics
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import realistic_arm as ra  # noqa: E402

LIMITS = [(lo, hi) for _, lo, hi in ra.JOINTS]


def interp_valid(world, a, b, cache):
    """Whether the straight joint segment a -> b (degrees) is free at 1-degree steps."""
    for q in (a, b):
        if any(v < lo - 1e-6 or v > hi + 1e-6 for v, (lo, hi) in zip(q, LIMITS)):
            return False
    d = max(abs(y - x) for x, y in zip(a, b))
    steps = max(1, math.ceil(d / 1.0))
    for s in range(steps + 1):
        t = s / steps
        q = tuple(round(x + (y - x) * t, 6) for x, y in zip(a, b))
        r = cache.get(q)
        if r is None:
            r = world.collides(list(q))
            cache[q] = r
        if r:
            return False
    return True


def path_valid(world, path, cache):
    return all(interp_valid(world, a, b, cache) for a, b in zip(path, path[1:]))


def path_length(path):
    """Joint-space length in radians (Euclidean per segment)."""
    return sum(math.radians(math.sqrt(sum((y - x) ** 2 for x, y in zip(a, b)))) for a, b in zip(path, path[1:]))


def free_pairs(world, count, rng, cache):
    pairs = []
    def free_pose():
        while True:
            q = [round(float(rng.uniform(lo, hi)), 4) for lo, hi in LIMITS]
            if not world.collides(q):
                return q
    while len(pairs) < count:
        a, b = free_pose(), free_pose()
        hard = not interp_valid(world, a, b, cache)
        pairs.append((a, b, hard))
    return pairs


def read_png(path):
    """8-bit gray or RGB PNG (as written by realistic_arm.write_png) -> HxW(x3) array."""
    import struct
    import zlib
    data = open(path, "rb").read()
    pos, idat = 8, b""
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind, chunk = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            w, h, _, ct = struct.unpack(">IIBB", chunk[:10])
        elif kind == b"IDAT":
            idat += chunk
    ch = 3 if ct == 2 else 1
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + w * ch)
    if np.any(raw[:, 0] != 0):
        raise ValueError(f"{path}: only unfiltered PNG rows are read here")
    return raw[:, 1:].reshape(h, w, ch) if ch == 3 else raw[:, 1:].reshape(h, w)


def free_space_report(binary, roadmap, set_dir, scene, views, robot_masks, work):
    """Free poses removed by the product's obstacle test and by the image test on exact
    masks, and colliding poses called free (against the geometric truth)."""
    out = os.path.join(work, f"free-{scene}.csv")
    subprocess.run([binary, "export", roadmap, "--obstacles", os.path.join(set_dir, "scenes", scene),
                    "--free", out], check=True, capture_output=True)
    with open(out) as f:
        free = {r["image"]: r["free"] == "true" for r in csv.DictReader(f)}
    with open(os.path.join(set_dir, "truth", "scenes", scene, "collisions.csv")) as f:
        truth = {r["image"]: r["geometric"] == "1" for r in csv.DictReader(f)}
    obst = [read_png(os.path.join(set_dir, "truth", "scenes", scene, "obstacle_mask", f"{v}.png")) > 0 for v in views]
    names = sorted(truth)
    exact_collides = {}
    for i, name in enumerate(names):
        exact_collides[name] = all(np.any(robot_masks[vi][i] & obst[vi]) for vi in range(len(views)))
    phys_free = [n for n in names if not truth[n]]
    return {
        "scene": scene,
        "free_removed": sum(not free[n] for n in phys_free) / len(phys_free),
        "free_removed_exact_masks": sum(exact_collides[n] for n in phys_free) / len(phys_free),
        "colliding_called_free": sum(free[n] for n in names if truth[n]),
        "colliding_called_free_exact_masks": sum(not exact_collides[n] for n in names if truth[n]),
    }


def run_ours(binary, roadmap, scene_dir, pairs, work, tag, extra):
    qpath = os.path.join(work, f"{tag}-pairs.csv")
    with open(qpath, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["from", "to"])
        for a, b, _ in pairs:
            w.writerow(["pose:" + ",".join(f"{v:.4f}" for v in a), "pose:" + ",".join(f"{v:.4f}" for v in b)])
    cmd = [binary, "plan", roadmap, "--obstacles", scene_dir, "--queries", qpath] + extra
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if proc.returncode not in (0, 2):
        sys.exit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
    lines = [json.loads(l) for l in proc.stdout.splitlines() if l.strip()]
    if len(lines) != len(pairs):
        sys.exit(f"{' '.join(cmd)}: {len(lines)} result lines for {len(pairs)} queries")
    out = []
    for (a, b, _), r in zip(pairs, lines):
        if not r["found"]:
            out.append({"found": False, "reason": r.get("reason", "")})
            continue
        path = [a] + [s["pose"] for s in r["path"]] + [b]
        rec = {"found": True, "path": path, "nodes": len(r["path"])}
        for k in ("query_ms", "length_before_shortcut", "length"):
            if k in r:
                rec[k] = r[k]
        out.append(rec)
    return out, wall, " ".join(os.path.relpath(c) if os.path.exists(c) else c for c in cmd)


def run_ompl(world, pairs, kind, roadmap_s, timeout_s):
    from ompl import base as ob, geometric as og, util as ou
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for i, (lo, hi) in enumerate(LIMITS):
        bounds.setLow(i, math.radians(lo))
        bounds.setHigh(i, math.radians(hi))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(lambda s: not world.collides([math.degrees(s[i]) for i in range(3)]))
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(math.radians(1.0) / space.getMaximumExtent())
    planner = og.PRM(si) if kind == "PRM" else og.RRTConnect(si)
    ss.setPlanner(planner)
    ss.setup()
    if kind == "PRM":
        planner.growRoadmap(roadmap_s)
    out = []

    def states(path):
        return [[math.degrees(path.getState(i)[j]) for j in range(3)] for i in range(path.getStateCount())]

    for a, b, _ in pairs:
        if kind == "PRM":
            planner.clearQuery()
        else:
            ss.clear()
        s, g = space.allocState(), space.allocState()
        for j in range(3):
            s[j], g[j] = math.radians(a[j]), math.radians(b[j])
        ss.setStartAndGoalStates(s, g)
        t = time.perf_counter()
        status = ss.solve(timeout_s)
        dt = time.perf_counter() - t
        exact = bool(status) and ss.haveExactSolutionPath()
        if not exact:
            out.append({"found": False, "time_s": dt})
            continue
        raw = states(ss.getSolutionPath())
        t2 = time.perf_counter()
        ss.simplifySolution()
        simp_dt = time.perf_counter() - t2
        simp = states(ss.getSolutionPath())
        out.append({"found": True, "path": raw, "simplified": simp, "time_s": dt, "simplify_s": simp_dt})
    return out


def summarize(name, recs, pairs, best, valid_key="valid", path_key="path"):
    n = len(pairs)
    found = [r["found"] for r in recs]
    valid = [r["found"] and r[valid_key] for r in recs]
    hard = [i for i, (_, _, h) in enumerate(pairs) if h]
    ratios = [path_length(r[path_key]) / best[i] for i, r in enumerate(recs) if valid[i] and best[i]]
    nf = sum(found)
    return {
        "planner": name,
        "found": nf / n,
        "valid_per_found": (sum(valid) / nf) if nf else 0.0,
        "found_and_valid": sum(valid) / n,
        "hard": len(hard),
        "found_and_valid_hard": (sum(valid[i] for i in hard) / len(hard)) if hard else float("nan"),
        "median_length_over_best": statistics.median(ratios) if ratios else float("nan"),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="dev")
    ap.add_argument("-n", "--count", type=int, default=None, help="poses (default: the split's)")
    ap.add_argument("--pairs", type=int, default=100)
    ap.add_argument("--scenes", default=None, help="comma-separated subset of the split's scenes")
    ap.add_argument("--work", default="target/realarm", help="where sets, roadmaps, results go")
    ap.add_argument("--roadmap", default="target/release/roadmap", help="the roadmap binary")
    ap.add_argument("--ompl-roadmap-s", type=float, default=1.0)
    ap.add_argument("--ompl-timeout-s", type=float, default=1.0)
    ap.add_argument("--no-ompl", action="store_true")
    ap.add_argument("--rebake", action="store_true")
    ap.add_argument("--plan-args", default="", help="extra `roadmap plan` arguments")
    ap.add_argument("--shadow-free-obstacles", action="store_true",
                    help="also run ours on obstacle scenes whose pixels differ from the background "
                         "only on the obstacles themselves (truth masks): what a shadow-aware obstacle "
                         "extraction could reach")
    a = ap.parse_args()

    split = ra.load_split(a.split)
    n = a.count or split["poses"]
    os.makedirs(a.work, exist_ok=True)
    set_dir = os.path.join(a.work, f"{a.split}-{n}")
    if not os.path.isdir(set_dir):
        t = time.perf_counter()
        ra.generate(a.split, set_dir, n)
        print(f"generated {set_dir} in {time.perf_counter() - t:.1f} s", file=sys.stderr)
    roadmap = set_dir + ".roadmap.ron"
    bake_cmd = [a.roadmap, "bake", set_dir, "-k", "10", "-o", roadmap]
    if a.rebake or not os.path.exists(roadmap):
        subprocess.run(bake_cmd, check=True, capture_output=True)
    world = ra.World(split)
    scenes = a.scenes.split(",") if a.scenes else list(split["scenes"])
    views = world.views
    names = sorted(os.listdir(os.path.join(set_dir, "masks", views[0])))
    robot_masks = [np.stack([read_png(os.path.join(set_dir, "masks", v, nm)) > 0 for nm in names]) for v in views]
    free_reports = []
    rows = {}
    per_scene = []
    ours_wall, ours_queries, ours_ms = 0.0, 0, []
    ompl_times = {"PRM": [], "RRTConnect": []}
    all_pairs = []
    recs_all = {}
    plan_cmds = []
    for si, scene in enumerate(scenes):
        world.set_scene(split["scenes"][scene])
        cache = {}
        rng = np.random.default_rng([split["seed"], 7, si])
        pairs = free_pairs(world, a.pairs, rng, cache)
        recs = {}
        extra = a.plan_args.split() if a.plan_args else []
        ours, wall, cmd = run_ours(a.roadmap, roadmap, os.path.join(set_dir, "scenes", scene), pairs, a.work, f"{a.split}-{scene}", extra)
        plan_cmds.append(cmd)
        ours_wall += wall
        ours_queries += len(pairs)
        ours_ms += [r["query_ms"] for r in ours if "query_ms" in r]
        recs["ours"] = ours
        if a.shadow_free_obstacles:
            sf_dir = os.path.join(a.work, f"{a.split}-shadow-free", scene)
            for v in views:
                bg = read_png(os.path.join(set_dir, "background", f"{v}.png"))
                sc = read_png(os.path.join(set_dir, "scenes", scene, "obstacle_scene", f"{v}.png"))
                m = read_png(os.path.join(set_dir, "truth", "scenes", scene, "obstacle_mask", f"{v}.png")) > 0
                img = np.where(m[:, :, None], sc, bg).astype(np.uint8)
                ra.write_png(os.path.join(sf_dir, "obstacle_scene", f"{v}.png"), img)
            recs["ours_shadow_free"], _, _ = run_ours(a.roadmap, roadmap, sf_dir, pairs, a.work,
                                                      f"{a.split}-{scene}-sf", extra)
        if not a.no_ompl:
            for kind in ("PRM", "RRTConnect"):
                recs[kind] = run_ompl(world, pairs, kind, a.ompl_roadmap_s, a.ompl_timeout_s)
                ompl_times[kind] += [r["time_s"] for r in recs[kind]]
        for name, rs in recs.items():
            for r in rs:
                if r["found"]:
                    r["valid"] = path_valid(world, r["path"], cache)
                    if "simplified" in r:
                        r["valid_simplified"] = path_valid(world, r["simplified"], cache)
        best = []
        for i in range(len(pairs)):
            cands = []
            for name, rs in recs.items():
                r = rs[i]
                if not r["found"]:
                    continue
                if name.startswith("ours") and r["valid"]:
                    cands.append(path_length(r["path"]))
                if r.get("valid_simplified"):
                    cands.append(path_length(r["simplified"]))
            best.append(min(cands) if cands else None)
        for name, rs in recs.items():
            recs_all.setdefault(name, []).extend(rs)
        recs_all.setdefault("_best", []).extend(best)
        all_pairs.extend(pairs)
        fails = [r.get("reason", "")[:80] for r in ours if not r["found"]]
        invalid = sum(1 for r in ours if r["found"] and not r["valid"])
        free_reports.append(free_space_report(a.roadmap, roadmap, set_dir, scene, views, robot_masks, a.work))
        per_scene.append({"scene": scene, "free_space": free_reports[-1], "hard": sum(h for _, _, h in pairs),
                          "ours": summarize("ours", ours, pairs, best), "ours_not_found": fails,
                          "ours_invalid": invalid})
        print(f"{scene}: ours {per_scene[-1]['ours']}", file=sys.stderr, flush=True)
    best = recs_all.pop("_best")
    table = [summarize("this project", recs_all["ours"], all_pairs, best)]
    if "ours_shadow_free" in recs_all:
        table.append(summarize("this project, shadow-free obstacle scenes", recs_all["ours_shadow_free"], all_pairs, best))
    if not a.no_ompl:
        for kind in ("PRM", "RRTConnect"):
            row = summarize(f"OMPL {kind}", recs_all[kind], all_pairs, best)
            simp = summarize(f"OMPL {kind}", recs_all[kind], all_pairs, best,
                             valid_key="valid_simplified", path_key="simplified")
            row["median_length_over_best_simplified"] = simp["median_length_over_best"]
            row["query_s_mean"] = statistics.mean(ompl_times[kind])
            row["query_s_median"] = statistics.median(ompl_times[kind])
            table.append(row)
    table[0]["batch_ms_per_query"] = 1000.0 * ours_wall / max(1, ours_queries)
    table[0]["in_process_ms_median"] = statistics.median(ours_ms) if ours_ms else None
    table[0]["in_process_ms_mean"] = statistics.mean(ours_ms) if ours_ms else None
    result = {
        "split": a.split, "count": n, "pairs_per_scene": a.pairs, "scenes": scenes,
        "date": datetime.date.today().isoformat(), "bake": " ".join(bake_cmd),
        "plan": plan_cmds, "table": table, "per_scene": per_scene, "free_space": free_reports,
    }
    out = os.path.join(a.work, f"{a.split}-results.json")
    with open(out, "w") as f:
        json.dump(result, f, indent=1)
    print(f"| {a.split} ({n} poses, {len(scenes)} scenes x {a.pairs} pairs, {sum(h for _, _, h in all_pairs)} hard) | found | valid / found | found and valid (hard) | median length / best | query |")
    print("|---|---|---|---|---|---|")
    for r in table:
        if r["planner"].startswith("this project"):
            q = f"{r['batch_ms_per_query']:.2f} ms per query (CLI batch)" if "batch_ms_per_query" in r else ""
            if r.get("in_process_ms_median") is not None:
                q += f", {r['in_process_ms_median']:.2f} ms in-process (median)"
            length = f"{r['median_length_over_best']:.3f}"
        else:
            q = f"{1000 * r['query_s_median']:.1f} ms (median solve)"
            length = f"{r['median_length_over_best']:.3f} ({r['median_length_over_best_simplified']:.3f} simplified)"
        print(f"| {r['planner']} | {r['found']:.3f} | {r['valid_per_found']:.3f} | {r['found_and_valid']:.3f} ({r['found_and_valid_hard']:.3f}) | {length} | {q} |")
    print()
    print("| scene | free poses removed (ours) | removed by the image test on exact masks | colliding called free (ours / exact masks) | ours: found and valid | not found: start not linked / goal in collision / no path / other | invalid |")
    print("|---|---|---|---|---|---|---|")
    for ps in per_scene:
        fs = ps["free_space"]
        reasons = ps["ours_not_found"]
        cats = [sum("start" in r and "linked" in r for r in reasons), sum("goal is in collision" in r for r in reasons),
                sum("no free path" in r for r in reasons)]
        cats.append(len(reasons) - sum(cats))
        print(f"| {ps['scene']} | {100 * fs['free_removed']:.1f} % | {100 * fs['free_removed_exact_masks']:.1f} % | "
              f"{fs['colliding_called_free']} / {fs['colliding_called_free_exact_masks']} | {ps['ours']['found_and_valid']:.2f} | "
              f"{' / '.join(map(str, cats))} | {ps['ours_invalid']} |")
    print(f"results: {out}", file=sys.stderr)
    sys.stdout.flush()
    world.close()
    os._exit(0)  # the OMPL bindings report leaks at interpreter exit


if __name__ == "__main__":
    main()
