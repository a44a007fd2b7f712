#!/usr/bin/env python3
"""Runs every documentation block fenced ```sh runnable``` as written, on the bundled assets.

Each block runs with bash -euo pipefail in its own scratch folder that holds a link to the
repository's assets/ (so relative paths like assets/robots/arm3 work and outputs land in the
scratch folder, never in the repository), with the release `roadmap` binary first on PATH.
Prints one line per block and a closing "N passed, N failed"; exits 1 if any block failed.

Usage: scripts/run-doc-commands.py [--roadmap target/release/roadmap]
"""
import argparse
import os
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
for d in ["tools", "worlds", "plugin", "examples", "assets/office", "assets/robots"]:
    DOCS += sorted((ROOT / d).glob("*.md"))


def runnable_blocks(path):
    """(first line number, text) of each ```sh runnable``` block of a Markdown file."""
    blocks, cur, start = [], None, 0
    for i, line in enumerate(path.read_text().splitlines(), 1):
        s = line.strip()
        if s.startswith("```"):
            if cur is not None:
                blocks.append((start, "\n".join(cur)))
                cur = None
            elif s[3:].split()[:2] in (["sh", "runnable"], ["bash", "runnable"]):
                cur, start = [], i + 1
            continue
        if cur is not None:
            cur.append(line)
    return blocks


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--roadmap", default=str(ROOT / "target/release/roadmap"))
    args = ap.parse_args()
    tool = pathlib.Path(args.roadmap).resolve()
    if not tool.is_file():
        sys.exit(f"{tool}: no such binary; build it with `cargo build --release -p visual_roadmap_tools`")
    bindir = tempfile.mkdtemp(prefix="doc-bin-")
    os.symlink(tool, os.path.join(bindir, "roadmap"))
    env = dict(os.environ, PATH=bindir + os.pathsep + os.environ["PATH"])
    passed = failed = 0
    for doc in DOCS:
        for line, text in runnable_blocks(doc):
            where = f"{doc.relative_to(ROOT)}:{line}"
            with tempfile.TemporaryDirectory(prefix="doc-run-") as scratch:
                os.symlink(ROOT / "assets", os.path.join(scratch, "assets"))
                r = subprocess.run(["bash", "-euo", "pipefail", "-c", text], cwd=scratch,
                                   env=env, capture_output=True, text=True)
            if r.returncode == 0:
                passed += 1
                print(f"ok   {where}")
            else:
                failed += 1
                print(f"FAIL {where} (exit {r.returncode})\n{text}\n--- stderr:\n{r.stderr[-3000:]}")
    print(f"docs: {passed} passed, {failed} failed")
    sys.exit(1 if failed or not passed else 0)


if __name__ == "__main__":
    main()
