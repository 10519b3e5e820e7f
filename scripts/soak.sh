#!/usr/bin/env bash
# Memory under load: bfp_force_node (constant-area glued pull,
# launch_config/bfp_pull.yaml) driven by `bfp load` at a rate for a long
# time, inside a private network namespace; the node's resident set
# (/proc/PID/status VmRSS) sampled every few seconds. Prints one JSON line:
#   {"check": "soak_rss", "rate": ..., "seconds": ..., "record": ...,
#    "warmup_s": ..., "samples": ..., "rss_kb": {"start": ..., "end": ...,
#    "min": ..., "max": ...}, "slope_kb_per_min": ...,
#    "slope_second_half_kb_per_min": ..., "load": <bfp load --json>}
# "start" is the first sample after the warm-up, the slopes are least-squares
# fits over the samples after the warm-up (and over their second half).
#
# Usage: scripts/soak.sh [--seconds S] [--rate HZ] [--interval S]
#                        [--warmup S] [--record] [--series FILE] [--domain N]
#   --seconds S    how long `bfp load` publishes (default 3600)
#   --rate HZ      piezo samples per second (default 5000)
#   --interval S   between two RSS samples (default 5)
#   --warmup S     samples before this are left out of the summary (default
#                  180: the RSS reaches its high-water mark in 2-3 min)
#   --record       the node records (--record FILE.mcap in a temporary folder)
#   --series FILE  also write the series, "seconds rss_kb anon_kb file_kb"
#                  per line (VmRSS, RssAnon, RssFile)
#   --domain N     ROS_DOMAIN_ID inside the namespace (default 96)
# BFP_BIN and BFP_NODE_BIN name other binaries; by default the release
# build's, built first. (needs scripts/setup-ros.sh's environment only for
# netns-run.sh; no Python ROS packages)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=3600
rate=5000
interval=5
warmup=180
record=0
series=""
domain=96
args=("$@")
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --rate) rate="$2"; shift 2 ;;
    --interval) interval="$2"; shift 2 ;;
    --warmup) warmup="$2"; shift 2 ;;
    --record) record=1; shift ;;
    --series) series="$2"; shift 2 ;;
    --domain) domain="$2"; shift 2 ;;
    -h|--help) sed -n '2,26p' "$0"; exit 0 ;;
    *) echo "soak.sh: unknown option $1" >&2; exit 2 ;;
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

tmp=$(mktemp -d)
node_pid=""
load_pid=""
cleanup() {
  [ -z "$load_pid" ] || kill "$load_pid" 2>/dev/null || true
  [ -z "$node_pid" ] || kill -INT "$node_pid" 2>/dev/null || true
  [ -z "$node_pid" ] || wait "$node_pid" 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT

rec_args=()
[ "$record" = 0 ] || rec_args=(--record "$tmp/soak.mcap")
"$node" --params-file launch_config/bfp_pull.yaml "${rec_args[@]}" \
  --ros-args -r __ns:=/soak >"$tmp/node.log" 2>&1 &
node_pid=$!
sleep 1
"$bfp" load --namespace /soak --rate "$rate" --seconds "$seconds" --amplitude 1e-6 --json \
  >"$tmp/load.json" 2>"$tmp/load.err" &
load_pid=$!

# t = seconds since bfp load started (it first waits for the node: the
# discovery probes are part of the warm-up).
start=$(date +%s.%N)
: >"$tmp/series"
while kill -0 "$load_pid" 2>/dev/null; do
  # VmRSS, and its anonymous (heap, stacks) and file-backed (the binary's
  # pages) parts.
  rss=$(awk '/^(VmRSS|RssAnon|RssFile):/ {printf "%s ", $2}' "/proc/$node_pid/status" 2>/dev/null || true)
  [ -z "$rss" ] && break
  now=$(date +%s.%N)
  awk -v a="$now" -v b="$start" -v r="$rss" 'BEGIN { printf "%.3f %s\n", a - b, r }' >>"$tmp/series"
  sleep "$interval"
done
wait "$load_pid" || true
load_pid=""
[ -z "$series" ] || cp "$tmp/series" "$series"
load=$(cat "$tmp/load.json" 2>/dev/null)
[ -n "$load" ] || load="{\"error\": $(python3 -c 'import json,sys; print(json.dumps(sys.stdin.read()[-500:]))' <"$tmp/load.err")}"

python3 - "$tmp/series" "$warmup" "$rate" "$seconds" "$record" "$load" <<'PY'
import json, sys
path, warmup, rate, seconds, record, load = sys.argv[1:]
rows = [list(map(float, l.split())) for l in open(path) if len(l.split()) == 4]
pts = [(r[0], r[1]) for r in rows]
after = [(t, r) for t, r in pts if t >= float(warmup)]
anon = [(r[0], r[2]) for r in rows if r[0] >= float(warmup)]

def slope(p):
    """Least-squares KB per minute; None with fewer than 3 points."""
    if len(p) < 3:
        return None
    n = len(p)
    mt = sum(t for t, _ in p) / n
    mr = sum(r for _, r in p) / n
    stt = sum((t - mt) ** 2 for t, _ in p)
    return 60.0 * sum((t - mt) * (r - mr) for t, r in p) / stt if stt > 0 else None

out = {"check": "soak_rss", "rate": float(rate), "seconds": float(seconds),
       "record": record == "1", "warmup_s": float(warmup), "samples": len(after)}
if after:
    rs = [r for _, r in after]
    out["rss_kb"] = {"start": rs[0], "end": rs[-1], "min": min(rs), "max": max(rs)}
    out["slope_kb_per_min"] = slope(after)
    out["slope_second_half_kb_per_min"] = slope(after[len(after) // 2:])
    out["anon_kb"] = {"start": anon[0][1], "end": anon[-1][1], "max": max(a for _, a in anon)}
    out["slope_anon_kb_per_min"] = slope(anon)
out["rss_kb_before_warmup_end"] = pts[0][1] if pts else None
out["load"] = json.loads(load)
print(json.dumps(out))
PY
