#!/usr/bin/env bash
# Remakes the two screenshots docs/recordings.md shows, in the real rerun 0.36.3 viewer run
# headless (Xvfb with software Vulkan). Needs: apt-get install xvfb mesa-vulkan-drivers
# imagemagick xdotool; pip install rerun-sdk==0.36.3 (RERUN names the viewer, default `rerun`).
# Run from the repository root after `cargo build --release`.
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
RERUN=${RERUN:-rerun}
OUT=assets/screenshots
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
$B --credit shared,coma,difference --record "$TMP/run.rrd" > /dev/null
$B fidelity --scenario warehouse8 --credit shared,coma,difference --budgets 16 --eval-episodes 1 \
  --decisions 10 --train-decisions 5 --every 2 --seeds 1 --record "$TMP/fidelity.rrd" > /dev/null

# shot FILE PNG [X Y]: opens FILE, clicks (X, Y) if given (the time ruler at 2 min), saves PNG.
shot() {
  HOME="$TMP/home-$(basename "$2")" Xvfb :98 -screen 0 1600x1000x24 -extension Composite > /dev/null 2>&1 &
  local xvfb=$!
  sleep 2
  HOME="$TMP/home-$(basename "$2")" DISPLAY=:98 "$RERUN" --bind 127.0.0.1 --port 0 "$1" > /dev/null 2>&1 &
  local viewer=$!
  sleep 30
  if [ $# -ge 4 ]; then
    DISPLAY=:98 xdotool mousemove "$3" "$4" mousedown 1 sleep 0.3 mouseup 1
    sleep 10
  fi
  DISPLAY=:98 import -window root "$2"
  kill "$viewer" 2> /dev/null || true
  sleep 1
  kill -9 "$viewer" 2> /dev/null || true
  kill "$xvfb" 2> /dev/null || true
}
shot "$TMP/run.rrd" "$OUT/recording-comparison.png" 760 815
shot "$TMP/fidelity.rrd" "$OUT/recording-training.png"
