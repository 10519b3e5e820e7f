#!/usr/bin/env bash
# Builds the Python package `bfp_force` (python/, PyO3 + maturin) and
# installs it into the repo's .venv/ (the ROS 2 venv of scripts/setup-ros.sh,
# so the rclpy tests can `import bfp_force`), with the pinned build backend
# and test extras of scripts/python-requirements.txt.
#
# The extension builds into the repository's target/ (a workspace member:
# the library's compiled dependencies are shared with the CLI's build);
# cargo decides what is out of date, so a second run takes seconds.
#
# Usage: scripts/setup-python.sh [--quiet]
# Environment: BFP_VENV (default: .venv; made with python3.11 -m venv if
#              missing, though scripts/setup-ros.sh normally makes it).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${BFP_VENV:-$ROOT/.venv}"
REQ="$ROOT/scripts/python-requirements.txt"
STAMPS="$VENV/.bfp-stamps"

quiet=0
for arg in "$@"; do
  case "$arg" in
    --quiet) quiet=1 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "setup-python.sh: unknown argument: $arg" >&2; exit 2 ;;
  esac
done
say() { [ "$quiet" = 1 ] || echo "setup-python: $*"; }
elapsed() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f s", b - a }'; }
t_start=$(date +%s.%N)

if [ ! -x "$VENV/bin/python" ]; then
  py=python3.11
  command -v "$py" >/dev/null 2>&1 || py=python3
  say "creating $VENV with $py"
  "$py" -m venv "$VENV"
fi
mkdir -p "$STAMPS"
pip_quiet=(-q)
[ "$quiet" = 1 ] && pip_quiet=(-qq)
req_hash="$(sha256sum "$REQ" | cut -c1-16)"
if [ "$(cat "$STAMPS/python" 2>/dev/null)" != "$req_hash" ]; then
  say "installing scripts/python-requirements.txt"
  PIP_DISABLE_PIP_VERSION_CHECK=1 "$VENV/bin/python" -m pip install "${pip_quiet[@]}" --prefer-binary -r "$REQ"
  echo "$req_hash" > "$STAMPS/python"
fi

# `pip install ./python` with the pinned maturin of the venv (no isolated
# build environment to download), into the repository's target/.
t=$(date +%s.%N)
say "building and installing python/ (bfp_force)"
PATH="$VENV/bin:$PATH" CARGO_TARGET_DIR="$ROOT/target" PIP_DISABLE_PIP_VERSION_CHECK=1 \
  "$VENV/bin/python" -m pip install "${pip_quiet[@]}" --no-build-isolation --no-deps "$ROOT/python"
"$VENV/bin/python" -c 'import bfp_force; bfp_force.Scene().solve(force=1e-11)'
say "bfp_force installed ($(elapsed "$t")); ready ($(elapsed "$t_start") in all)"
