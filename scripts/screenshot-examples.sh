#!/usr/bin/env bash
# Runs every example with `--screenshot` under Xvfb (software Vulkan: llvmpipe), checks each
# PNG is a rendered scene (not blank), and runs the examples crate's own tests.
#
#   scripts/screenshot-examples.sh [out-dir]        # default target/screenshots
#
# Needs the Debian packages xvfb and mesa-vulkan-drivers (and the X/Vulkan runtime
# libraries they pull in): `apt-get install -y xvfb mesa-vulkan-drivers`. With `--install`
# as the first argument it installs them itself when missing (as root).
set -euo pipefail
cd "$(dirname "$0")/.."

if [[ "${1:-}" == "--install" ]]; then
    shift
    if ! command -v xvfb-run >/dev/null || ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq xvfb mesa-vulkan-drivers >/dev/null; } \
            || { echo "cannot install xvfb / mesa-vulkan-drivers here" >&2; exit 2; }
    fi
fi
out="${1:-target/screenshots}"
if ! command -v xvfb-run >/dev/null; then
    echo "xvfb-run not found: apt-get install -y xvfb mesa-vulkan-drivers" >&2
    exit 2
fi
mkdir -p "$out"

cargo build --locked -p visual_roadmap_examples --examples --bins
cargo test --locked -p visual_roadmap_examples --lib --bins

status=0
run() { # name frames
    local name="$1" frames="$2" png="$out/$1.png"
    rm -f "$png"
    echo "== $name: $frames frames -> $png"
    local t0=$SECONDS
    if ! timeout 900 xvfb-run -a -s "-screen 0 1280x720x24" \
        "target/debug/examples/$name" --screenshot "$png" --frames "$frames"; then
        echo "FAILED: $name exited non-zero" >&2
        status=1
        return
    fi
    echo "   $name took $((SECONDS - t0)) s"
    target/debug/check_screenshot "$png" || status=1
}
run virtual_office "${OFFICE_FRAMES:-240}"
run idle_head 90
run robot_playback 50
exit $status
