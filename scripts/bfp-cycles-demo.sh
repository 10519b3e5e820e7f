#!/usr/bin/env bash
# A BFP run with known truth, live and offline: the node (recording) and the
# fake instrument's BFP cycle mode (36 touch-hold-retract cycles at 1 kHz,
# bonds and no bonds, ramps at 100/300/1000 pN/s and clamps at 20/25 pN,
# 1 nm of tracking noise; the same design as tests/rclpy/test_contact_events.py),
# inside a private network namespace; then `bfp analyze --events` of the
# recording: the table, the CSV, the JSON and the figure.
#
# Usage: scripts/bfp-cycles-demo.sh [OUT_DIR]   (default: /tmp/bfp-cycles)
# Writes OUT_DIR/{run.mcap,truth.json,events.csv,events.json,events.svg,node.log}.
# Needs: cargo build --release, scripts/setup-ros.sh.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-/tmp/bfp-cycles}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
cd "$ROOT"
[ -x target/release/bfp_force_node ] && [ -x target/release/bfp ] || { echo "build first: cargo build --release" >&2; exit 1; }
[ -x .venv/bin/python ] || { echo "set up first: scripts/setup-ros.sh" >&2; exit 1; }
rm -f "$OUT/run.mcap"
scripts/netns-run.sh --domain 61 -- bash -c '
  set -euo pipefail
  out="$1"
  target/release/bfp_force_node --params-file launch_config/bfp_pull.yaml --record "$out/run.mcap" \
    > "$out/node.log" 2>&1 &
  node=$!
  .venv/bin/python tests/rclpy/fake_instrument.py --wave bfp --cycles 36 --rate 1000 --speed 4 \
    --seed 11 --bond-probability 0.6 --loading-rates 1e-10,3e-10,1e-9 --clamp-forces 0,0,2e-11,2.5e-11 \
    --contact-times 0.1,0.2,0.3 --compressive-force 2e-11 --bell 0.1,6e-12 --min-rupture-force 2e-11 \
    --lifetime-range 0.05,1.0 --tracking-noise 1e-9 --params launch_config/bfp_pull.yaml \
    --wait-subscribers 1 --linger 1 --quiet --truth "$out/truth.json"
  kill -TERM "$node"   # a background job of this shell ignores SIGINT; SIGTERM finishes the file too
  wait "$node"
' _ "$OUT"
target/release/bfp analyze "$OUT/run.mcap" --events --csv "$OUT/events.csv" --plot "$OUT/events.svg"
target/release/bfp analyze "$OUT/run.mcap" --events --json > "$OUT/events.json"
echo "wrote $OUT/{run.mcap,truth.json,events.csv,events.json,events.svg}"
