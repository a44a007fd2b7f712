#!/usr/bin/env python3
"""What each Bevy feature of the examples package costs in build time.

Reads one `cargo build --timings` report of the examples (the HTML cargo writes under
`target/cargo-timings/`) and, for each feature in the `bevy` dependency of
`examples/Cargo.toml`, asks `cargo tree` which crates the build would lose without it (the
feature's list edited in a scratch copy of the workspace, nothing built). A feature's cost is
the compile time of the crates only it brings in (their units' durations summed, build
scripts included), and its share of the build's CPU time.

    cargo build -p visual_roadmap_examples --example virtual_office --timings
    python3 scripts/bevy-feature-costs.py target/cargo-timings/cargo-timing.html

What this cannot see: a feature that only switches code on inside a crate that stays (e.g.
`multi_threaded` in bevy_ecs, `bevy_pbr` in bevy_internal's glue) costs that crate more
without removing it, and reads 0 here. Writes a Markdown table to stdout.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def unit_data(html: Path) -> list[dict]:
    text = html.read_text()
    m = re.search(r"const UNIT_DATA = (\[.*?\]);\n", text, re.S)
    if not m:
        sys.exit(f"{html}: no UNIT_DATA in this file: is it a cargo --timings report?")
    return json.loads(m.group(1))


def bevy_features(manifest: str) -> tuple[list[str], re.Match]:
    m = re.search(r'bevy = \{ version = "[^"]+", default-features = false, features = \[(.*?)\] \}',
                  manifest, re.S)
    if not m:
        sys.exit("examples/Cargo.toml: no `bevy = { version, default-features = false, features = [..] }` line")
    feats = re.findall(r'"([^"]+)"', m.group(1))
    return feats, m


def crate_set(work: Path) -> set[str]:
    out = subprocess.run(
        ["cargo", "tree", "-p", "visual_roadmap_examples", "--offline", "-e", "normal,build",
         "--prefix", "none", "--format", "{p}"],
        cwd=work, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(out.stderr.strip().splitlines()[-1] if out.stderr.strip() else "cargo tree failed")
    crates = set()
    for line in out.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2:
            crates.add(f"{parts[0]} {parts[1].lstrip('v')}")
    return crates


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("timings", type=Path, help="cargo-timing.html of a build of the examples")
    ap.add_argument("--top", type=int, default=15, help="also list the N slowest crates")
    args = ap.parse_args()

    units = unit_data(args.timings)
    per_crate: dict[str, float] = {}
    for u in units:
        key = f"{u['name']} {u['version']}"
        per_crate[key] = per_crate.get(key, 0.0) + float(u["duration"])
    total = sum(per_crate.values())
    wall = max(float(u["start"]) + float(u["duration"]) for u in units)

    manifest_path = ROOT / "examples" / "Cargo.toml"
    manifest = manifest_path.read_text()
    feats, m = bevy_features(manifest)

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp) / "ws"
        # A scratch copy with only what cargo needs to resolve: manifests, lock file, sources.
        shutil.copytree(ROOT, work, ignore=shutil.ignore_patterns("target", "assets", ".git", "fuzz"))
        all_crates = crate_set(work)
        rows = []
        for f in feats:
            rest = [g for g in feats if g != f]
            body = ", ".join(f'"{g}"' for g in rest)
            edited = manifest[:m.start(1)] + body + manifest[m.end(1):]
            (work / "examples" / "Cargo.toml").write_text(edited)
            try:
                without = crate_set(work)
            except RuntimeError as e:
                rows.append((f, None, [], str(e)))
                continue
            gone = sorted(all_crates - without)
            cost = sum(per_crate.get(c, 0.0) for c in gone)
            rows.append((f, cost, gone, ""))
        (work / "examples" / "Cargo.toml").write_text(manifest)

    print(f"Build: {len(per_crate)} crates, {total:.0f} s of unit time, {wall:.0f} s wall "
          f"(from {args.timings}).\n")
    print("| feature | crates only it brings | their unit time (s) | share of unit time |")
    print("|---|---|---:|---:|")
    for f, cost, gone, err in sorted(rows, key=lambda r: -(r[1] or 0)):
        if cost is None:
            print(f"| `{f}` | (cannot be removed alone: {err}) | | |")
            continue
        names = ", ".join(c.split()[0] for c in gone[:8]) + (f" and {len(gone) - 8} more" if len(gone) > 8 else "")
        print(f"| `{f}` | {len(gone)}{': ' + names if gone else ''} | {cost:.1f} | {100 * cost / total:.1f} % |")
    print(f"\n| slowest crates | unit time (s) |\n|---|---:|")
    for c, d in sorted(per_crate.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"| {c} | {d:.1f} |")


if __name__ == "__main__":
    main()
