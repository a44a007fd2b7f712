#!/usr/bin/env bash
# Runs every cargo-fuzz target of fuzz/ for a fixed time each and fails on the first crash
# (docs/reliability.md, Fuzzing). Usage: scripts/fuzz.sh [SECONDS_PER_TARGET] (default 25).
#
# cargo-fuzz is installed pinned and --locked into $FUZZ_TOOLS (default target/fuzz-tools,
# kept between runs). The targets need a nightly compiler (sanitizer flags): the installed
# `nightly` toolchain when rustup has one (and FUZZ_STABLE is unset), else the stable compiler
# with RUSTC_BOOTSTRAP=1.
# A crash leaves its input in fuzz/artifacts/<target>/: turn it into a regression test in
# the core's tests, then commit the input to fuzz/corpus/<target>/.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-25}"
CARGO_FUZZ_VERSION=0.13.2
tools="${FUZZ_TOOLS:-$PWD/target/fuzz-tools}"
export PATH="$tools/bin:$PATH"
if ! cargo-fuzz --version 2>/dev/null | grep -q " $CARGO_FUZZ_VERSION\$"; then
    echo "== installing cargo-fuzz $CARGO_FUZZ_VERSION into $tools"
    cargo install cargo-fuzz --version "$CARGO_FUZZ_VERSION" --locked --root "$tools" -q
fi
if [[ -z "${FUZZ_STABLE:-}" ]] && rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
    toolchain=(+nightly)
    echo "== fuzzing with $(rustc +nightly --version)"
else
    toolchain=()
    export RUSTC_BOOTSTRAP=1
    echo "== no nightly toolchain: fuzzing with $(rustc --version) and RUSTC_BOOTSTRAP=1"
fi
# The fuzz workspace has its own lock file (fuzz/Cargo.lock, used --locked by cargo-fuzz
# through the committed file) and builds into target/fuzz.
targets=(roadmap_file poses_csv joints_ron exemplars_ron node_masks behaviour_config atlas_layout)
t0=$SECONDS
# Release builds with debug assertions: an arithmetic overflow on any input is a crash too.
fuzz=(fuzz)
opts=(--release --debug-assertions --target-dir "${FUZZ_TARGET_DIR:-target/fuzz}")
cargo "${toolchain[@]}" "${fuzz[@]}" build "${opts[@]}"
echo "== fuzz targets built in $((SECONDS - t0)) s"
for t in "${targets[@]}"; do
    corpus="target/fuzz-corpus/$t"
    mkdir -p "$corpus"
    # Work on a copy: the committed seeds stay as they are.
    cp -n "fuzz/corpus/$t/"* "$corpus/" 2>/dev/null || true
    t1=$SECONDS
    # -rss_limit_mb: a reader that allocates without bound fails here too.
    cargo "${toolchain[@]}" "${fuzz[@]}" run "${opts[@]}" "$t" "$corpus" -- \
        -max_total_time="$secs" -rss_limit_mb=2048 -timeout=10 -print_final_stats=0 \
        2> "target/fuzz-$t.log" || {
        tail -40 "target/fuzz-$t.log" >&2
        echo "== fuzz target $t crashed: its input is in fuzz/artifacts/$t/" >&2
        exit 1
    }
    runs=$(grep -o 'Done [0-9]* runs' "target/fuzz-$t.log" | tail -1 || true)
    echo "== fuzz $t: ${runs:-done} in $((SECONDS - t1)) s, no crash"
done
echo "== fuzzing took $((SECONDS - t0)) s"
