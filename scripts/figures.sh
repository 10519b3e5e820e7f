#!/usr/bin/env bash
# Regenerates every figure of README.md and docs/ (issue 27), each by the
# command written here, so that none can go stale:
#
#   docs/example-curve.svg    bfp curve, the paper's example cell, 0 to 0.95 f_max
#   docs/cantilever-push.svg  bfp curve, launch_config/push_cantilever.yaml, a 250 pN push
#   docs/fit-stiffness.svg    the fake instrument's nine cantilever curves (docs/fit-stiffness.md)
#                             through bfp fit-stiffness
#   docs/kinetics.svg         scripts/synthetic-events.py (seed 1) through bfp kinetics
#   docs/tier-tradeoff.svg    bfp bench (timings: run it on a quiet machine)
#   docs/contact-events.svg   scripts/bfp-cycles-demo.sh: the node and the fake instrument's BFP
#                             cycles in a private network namespace, then bfp analyze --events
#   docs/demo.svg             bfp_force_node --demo --record for 12 s in a private network
#                             namespace, then bfp analyze --plot
#
# Usage: scripts/figures.sh [--only NAME[,NAME...]] [--skip NAME[,NAME...]]
#   NAME: curve, fit, kinetics, bench, events, demo (default: all).
# curve, fit, kinetics and bench need only the release build of bfp; events
# and demo need the node, scripts/setup-ros.sh's venv and a network namespace
# (scripts/netns-run.sh: root or unprivileged user namespaces).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
only="curve,fit,kinetics,bench,events,demo"
skip=""
while [ $# -gt 0 ]; do
  case "$1" in
    --only) only="${2:?--only needs names}"; shift 2 ;;
    --skip) skip="${2:?--skip needs names}"; shift 2 ;;
    -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
    *) echo "figures.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
want() { [[ ",$only," == *",$1,"* && ",$skip," != *",$1,"* ]]; }
BFP=target/release/bfp
need_node=0
if want events || want demo; then need_node=1; fi
if [ "$need_node" = 1 ]; then
  cargo build --release --bin bfp --bin bfp_force_node
else
  cargo build --release --bin bfp
fi
PY=python3
[ -x .venv/bin/python ] && PY=.venv/bin/python
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

if want curve; then
  # 0.95 of the example cell's force maximum (887.5 pN).
  $BFP curve --from 0 --to 8.43e-10 --points 80 --plot docs/example-curve.svg
  $BFP curve --params launch_config/push_cantilever.yaml --from 0 --to -2.5e-10 --points 80 \
    --plot docs/cantilever-push.svg
fi

if want fit; then
  # docs/fit-stiffness.md's example, as written there.
  $PY tests/rclpy/fake_instrument.py --wave cantilever --rate 1000 --no-publish \
    --stiffness 7.1e-3 --pressure-steps 150,245.16625,400 --csv "$WORK/fig4.csv" \
    --truth "$WORK/truth.json" > /dev/null
  $BFP fit-stiffness "$WORK/fig4.csv" --params launch_config/push_cantilever.yaml \
    --beam-length 200e-6 --contact-distance 176.7e-6 --plot docs/fit-stiffness.svg > /dev/null
fi

if want kinetics; then
  # docs/kinetics.md's example, as written there.
  $PY scripts/synthetic-events.py > "$WORK/events.csv"
  $BFP kinetics "$WORK/events.csv" --plot docs/kinetics.svg > /dev/null
fi

if want bench; then
  $BFP bench --plot docs/tier-tradeoff.svg > /dev/null
fi

if want events; then
  scripts/bfp-cycles-demo.sh "$WORK/cycles" > /dev/null
  cp "$WORK/cycles/events.svg" docs/contact-events.svg
fi

if want demo; then
  # A few of the demo's 5 s cycles; SIGINT finishes the recording.
  scripts/netns-run.sh --domain 62 -- \
    timeout -s INT -k 20 12 target/release/bfp_force_node --demo --record "$WORK/demo.mcap" \
    > "$WORK/demo.log" 2>&1 || true
  $BFP analyze "$WORK/demo.mcap" --plot docs/demo.svg > /dev/null
fi
echo "figures.sh: done ($only${skip:+, less $skip})"
