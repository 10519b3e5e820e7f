#!/usr/bin/env bash
# The latency figures of docs/tiers.md: `bfp load` against bfp_force_node at 1, 10
# and 20 kHz, constant area and K_A, quiet and noisy (0.5 Pa) pressure, and
# against a plain rclpy echo node (tests/rclpy/bench_latency.py --echo-node)
# at the same rates. Everything inside a private network namespace; one
# JSON line per run on stdout:
#   {"target": ..., "scene": ..., "noise_pa": ..., "rate": ..., <bfp load --json>}
# and, per scene and rate, the noise check the rclpy test used to assert
# (a latency is a benchmark's figure, not a test's): the noisy run's p99
# within 3 times the quiet one's plus 5 ms,
#   {"check": "noisy_p99", "scene": ..., "rate": ..., "quiet_ms": ..., "noisy_ms": ..., "ok": ...}
#
# With --record, instead: the constant-area scene at 5 kHz (--rates sets
# another rate) without and then with the node recording (`--record
# FILE.mcap`, into a temporary folder), both lines as above with "record":
# false/true, then the check that recording stays off the sample path, the
# recording run's p99 within 1.3 times the plain one's,
#   {"check": "record_p99", "rate": ..., "plain_ms": ..., "recording_ms": ...,
#    "ratio": ..., "recording_mb": ..., "ok": ...}
#
# Usage: scripts/bench-load.sh [--seconds S] [--rates "1000 10000 20000"]
#                              [--domain N] [--no-echo] [--record]
#   --domain N   the ROS_DOMAIN_ID inside the namespace (default 91)
#   --no-echo    skip the rclpy echo runs
#   --record     the recording comparison (default rate 5000)
# BFP_BIN and BFP_NODE_BIN name other binaries (a before/after comparison);
# by default the release build's, built first.
# (needs the release build and scripts/setup-ros.sh's .venv)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=10
rates="1000 10000 20000"
domain=91
echo_runs=1
record=0
rates_given=0
args=("$@")
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --rates) rates="$2"; rates_given=1; shift 2 ;;
    --record) record=1; shift ;;
    --domain) domain="$2"; shift 2 ;;
    --no-echo) echo_runs=0; shift ;;
    *) echo "bench-load.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [ -z "${BFP_NETNS:-}" ]; then
  exec scripts/netns-run.sh --domain "$domain" -- "$0" "${args[@]}"
fi
if [ -z "${BFP_BIN:-}${BFP_NODE_BIN:-}" ]; then
  cargo build --release --quiet --bin bfp --bin bfp_force_node
fi
bfp=${BFP_BIN:-target/release/bfp}
node=${BFP_NODE_BIN:-target/release/bfp_force_node}

# Constant area (the paper's cell) and K_A (0.5 N/m), both glued, pulled.
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed 's/^    area_modulus: .*/    area_modulus: 0.5/' launch_config/bfp_pull.yaml > "$tmp/ka.yaml"

run() { # target scene-file noise rate [recording-file]
  local target=$1 file=$2 noise=$3 rate=$4 rec=${5:-} pid
  local rec_args=()
  [ -z "$rec" ] || rec_args=(--record "$rec")
  if [ "$target" = node ]; then
    "$node" --params-file "$file" "${rec_args[@]}" --ros-args -r __ns:=/load >"$tmp/node.log" 2>&1 &
  else
    .venv/bin/python tests/rclpy/bench_latency.py --echo-node /load >"$tmp/node.log" 2>&1 &
  fi
  pid=$!
  sleep 1
  local out
  out=$("$bfp" load --namespace /load --rate "$rate" --seconds "$seconds" \
        --pressure-noise "$noise" --amplitude 1e-6 --json || echo '{"error": "bfp load failed"}')
  kill -INT "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  local recorded=""
  [ "$record" = 0 ] || recorded=", \"record\": $([ -n "$rec" ] && echo true || echo false)"
  printf '{"target": "%s", "scene": "%s", "noise_pa": %s, "rate": %s%s, "load": %s}\n' \
    "$target" "$(basename "$file" .yaml)" "$noise" "$rate" "$recorded" "$out"
}

if [ "$record" = 1 ]; then
  [ "$rates_given" = 1 ] || rates=5000
  for rate in $rates; do
    plain=$(run node launch_config/bfp_pull.yaml 0 "$rate")
    echo "$plain"
    recorded=$(run node launch_config/bfp_pull.yaml 0 "$rate" "$tmp/rec.mcap")
    echo "$recorded"
    mb=$(du -m "$tmp/rec.mcap" 2>/dev/null | cut -f1 || echo null)
    rm -f "$tmp/rec.mcap"
    python3 - "$plain" "$recorded" "${mb:-null}" <<'PY'
import json, sys
p, r = (json.loads(a) for a in sys.argv[1:3])
pp, rp = p["load"].get("p99_ms"), r["load"].get("p99_ms")
ratio = rp / pp if pp and rp is not None else None
print(json.dumps({"check": "record_p99", "rate": p["rate"], "plain_ms": pp, "recording_ms": rp,
                  "ratio": ratio, "recording_mb": json.loads(sys.argv[3]),
                  "ok": ratio is not None and ratio <= 1.3}))
PY
  done
  exit 0
fi

noise_check() { # quiet-line noisy-line
  python3 - "$1" "$2" <<'PY'
import json, sys
q, n = (json.loads(a) for a in sys.argv[1:])
qp, np_ = q["load"].get("p99_ms"), n["load"].get("p99_ms")
ok = qp is not None and np_ is not None and np_ <= 3.0 * qp + 5.0
print(json.dumps({"check": "noisy_p99", "scene": q["scene"], "rate": q["rate"],
                  "quiet_ms": qp, "noisy_ms": np_, "ok": ok}))
PY
}

for rate in $rates; do
  for file in launch_config/bfp_pull.yaml "$tmp/ka.yaml"; do
    quiet=$(run node "$file" 0 "$rate")
    echo "$quiet"
    noisy=$(run node "$file" 0.5 "$rate")
    echo "$noisy"
    noise_check "$quiet" "$noisy"
  done
  if [ "$echo_runs" = 1 ]; then
    run rclpy_echo launch_config/bfp_pull.yaml 0 "$rate"
  fi
done
