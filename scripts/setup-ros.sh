#!/usr/bin/env bash
# Installs everything the ROS 2 side of bfp_force needs, into the repo's .venv/:
#   - the ROS 2 Kilted wheels (rclpy, rmw_fastrtps_cpp, the message packages),
#     the interface-package build tools and the test tools, all pinned in
#     scripts/ros-requirements.txt;
#   - a fix-up of the message wheels' CMake export files (they name the include
#     folders of the machine the wheels were built on);
#   - msg/bfp_interfaces, built with plain CMake + Ninja and installed into the
#     venv, so `import bfp_interfaces.msg` works in the venv's python;
#   - Debian packages the DDS tests need (iproute2, util-linux), if missing.
#
# Idempotent: each step leaves a stamp in .venv/.bfp-stamps/ keyed on the hash
# of what it depends on, so a second run only checks and takes seconds.
#
# Usage: scripts/setup-ros.sh [--force] [--quiet]
#        scripts/setup-ros.sh --freeze   # print the venv's closure in the
#                                        # requirements-file format
# Environment: PYTHON (interpreter to build the venv from; must be CPython 3.11,
#              default: python3.11, else python3), BFP_VENV (default: .venv).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${BFP_VENV:-$ROOT/.venv}"
REQ="$ROOT/scripts/ros-requirements.txt"
PKG="$ROOT/msg/bfp_interfaces"
STAMPS="$VENV/.bfp-stamps"
BUILD="$VENV/.build/bfp_interfaces"

force=0
quiet=0
freeze=0
for arg in "$@"; do
  case "$arg" in
    --force) force=1 ;;
    --quiet) quiet=1 ;;
    --freeze) freeze=1 ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "setup-ros.sh: unknown argument: $arg" >&2; exit 2 ;;
  esac
done

t_start=$(date +%s.%N)
say() { [ "$quiet" = 1 ] || echo "setup-ros: $*"; }
elapsed() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f s", b - a }'; }
hash_of() { sha256sum "$@" | sha256sum | cut -c1-16; }

if [ "$freeze" = 1 ]; then
  exec "$VENV/bin/python" - <<'EOF'
import importlib.metadata as md
rows = []
for d in md.distributions():
    # The ROS wheels also carry the egg-info of the ament packages inside them
    # (rclpy, std_msgs, ...): those are not PyPI distributions.
    if str(getattr(d, "_path", "")).endswith(".egg-info"):
        continue
    name = d.metadata["Name"]
    if name.lower() in ("pip", "setuptools", "wheel"):
        continue
    rows.append((name.lower(), name, d.version))
for _, name, version in sorted(rows):
    print(f"{name}=={version}")
EOF
fi

# ---------------------------------------------------------------- Debian tools
need_apt=()
command -v ip >/dev/null 2>&1 || need_apt+=(iproute2)
command -v unshare >/dev/null 2>&1 || need_apt+=(util-linux)
command -v sha256sum >/dev/null 2>&1 || need_apt+=(coreutils)
command -v g++ >/dev/null 2>&1 || need_apt+=(g++)
if [ "${#need_apt[@]}" -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    say "apt-get install ${need_apt[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
  else
    echo "setup-ros: missing ${need_apt[*]} (install them; not root or no apt-get)" >&2
    exit 1
  fi
fi

# ---------------------------------------------------------------- Python 3.11
if [ -z "${PYTHON:-}" ]; then
  if command -v python3.11 >/dev/null 2>&1; then PYTHON=python3.11; else PYTHON=python3; fi
fi
pyver="$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || true)"
if [ "$pyver" != "3.11" ]; then
  echo "setup-ros: the ROS 2 Kilted wheels are built for CPython 3.11; $PYTHON is '${pyver:-missing}'." >&2
  echo "           Set PYTHON=/path/to/python3.11." >&2
  exit 1
fi
# The interface build compiles a CPython extension: it needs Python.h, and the
# venv module (Debian splits both off).
if ! "$PYTHON" - <<'EOF' 2>/dev/null
import os, sysconfig, venv, ensurepip
raise SystemExit(0 if os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")) else 1)
EOF
then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && [ "$(readlink -f "$(command -v "$PYTHON")")" = "$(readlink -f /usr/bin/python3.11 2>/dev/null)" ]; then
    say "apt-get install python3.11-dev python3.11-venv"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends python3.11-dev python3.11-venv >/dev/null
  else
    echo "setup-ros: $PYTHON lacks Python.h or the venv module (install its -dev/-venv parts)" >&2
    exit 1
  fi
fi

[ "$force" = 1 ] && rm -rf "$STAMPS" "$BUILD"

# ---------------------------------------------------------------- venv + wheels
py_id="$("$PYTHON" -c 'import sys; print(sys.version)')"
req_hash="$( { cat "$REQ"; echo "$py_id"; } | sha256sum | cut -c1-16)"
if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c 'import sys; assert sys.version_info[:2] == (3, 11)' 2>/dev/null; then
  t=$(date +%s.%N)
  rm -rf "$VENV"
  "$PYTHON" -m venv "$VENV"
  say "created $VENV ($(elapsed "$t"))"
fi
mkdir -p "$STAMPS"
if [ "$(cat "$STAMPS/wheels" 2>/dev/null)" != "$req_hash" ]; then
  t=$(date +%s.%N)
  say "installing the pinned wheels (scripts/ros-requirements.txt)"
  pip_quiet=(-q)
  [ "$quiet" = 1 ] && pip_quiet=(-qq)
  PIP_DISABLE_PIP_VERSION_CHECK=1 "$VENV/bin/python" -m pip install "${pip_quiet[@]}" \
    --prefer-binary -r "$REQ"
  rm -f "$STAMPS/interfaces"   # a new set of wheels means a rebuild
  echo "$req_hash" > "$STAMPS/wheels"
  say "wheels installed ($(elapsed "$t"))"
fi

# ---------------------------------------------------------------- CMake fix-up
# The message wheels' share/*/cmake/*Export.cmake name the Python and numpy
# include folders of the wheel build machine (/opt/python/cp311-cp311/...).
# Rewrite every such folder to this venv's. Cheap and idempotent: run always,
# so wheels installed by hand since the last run are fixed too.
"$VENV/bin/python" - "$VENV" <<'EOF'
import glob, os, re, sys, sysconfig
import numpy
venv = sys.argv[1]
py_inc = sysconfig.get_paths()["include"]
np_inc = numpy.get_include()
changed = 0
pat = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES\s+")([^"]*)(")')
def fix(m):
    out = []
    for p in m.group(2).split(";"):
        if re.search(r"/include/python3\.\d+$", p) and not os.path.isdir(p):
            p = py_inc
        elif re.search(r"/numpy/(_core|core)/include$", p) and not os.path.isdir(p):
            p = np_inc
        out.append(p)
    return m.group(1) + ";".join(out) + m.group(3)
for f in glob.glob(os.path.join(venv, "share", "*", "cmake", "*.cmake")):
    with open(f, encoding="utf-8") as fh:
        text = fh.read()
    if "INTERFACE_INCLUDE_DIRECTORIES" not in text:
        continue
    new = pat.sub(fix, text)
    if new != text:
        with open(f, "w", encoding="utf-8") as fh:
            fh.write(new)
        changed += 1
if changed:
    print(f"setup-ros: fixed include folders in {changed} CMake export files")
EOF

# ---------------------------------------------------------------- bfp_interfaces
pkg_files=("$PKG/package.xml" "$PKG/CMakeLists.txt" "$PKG"/msg/*.msg "$PKG"/srv/*.srv)
if_hash="$( { hash_of "${pkg_files[@]}"; echo "$req_hash"; } | sha256sum | cut -c1-16)"
verify() {
  "$VENV/bin/python" - <<'EOF'
import bfp_interfaces.msg, bfp_interfaces.srv, rclpy
from rclpy.serialization import serialize_message, deserialize_message
from bfp_interfaces.msg import ForceEstimate, Stiffness
from bfp_interfaces.srv import RecomputeStiffness
m = ForceEstimate(force=1.5e-12, tier="exact", status=ForceEstimate.PAST_FORCE_MAXIMUM)
assert deserialize_message(serialize_message(m), ForceEstimate) == m
s = Stiffness(k_eq29=2.0e-4)
assert deserialize_message(serialize_message(s), Stiffness) == s
from bfp_interfaces.msg import ContactEvent
e = ContactEvent(cycle=3, bond=True, rupture_force=2.5e-11)
assert deserialize_message(serialize_message(e), ContactEvent) == e
RecomputeStiffness.Request(pressure=245.0); RecomputeStiffness.Response(success=True)
EOF
}
if [ "$(cat "$STAMPS/interfaces" 2>/dev/null)" != "$if_hash" ]; then
  t=$(date +%s.%N)
  say "building msg/bfp_interfaces into the venv"
  export PATH="$VENV/bin:$PATH"
  export AMENT_PREFIX_PATH="$VENV"
  export CMAKE_PREFIX_PATH="$VENV"
  rm -rf "$BUILD"
  mkdir -p "$BUILD"
  log="$BUILD.log"
  if ! {
    "$VENV/bin/cmake" -S "$PKG" -B "$BUILD" -G Ninja \
      -DCMAKE_MAKE_PROGRAM="$VENV/bin/ninja" \
      -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_INSTALL_PREFIX="$VENV" \
      -DCMAKE_PREFIX_PATH="$VENV" \
      -DPython3_EXECUTABLE="$VENV/bin/python" \
      -DPython3_FIND_VIRTUALENV=ONLY \
      -DBUILD_TESTING=OFF &&
    "$VENV/bin/cmake" --build "$BUILD" &&
    "$VENV/bin/cmake" --install "$BUILD"
  } >"$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "setup-ros: building bfp_interfaces failed; full log: $log" >&2
    exit 1
  fi
  if ! verify; then
    echo "setup-ros: bfp_interfaces built but does not import; build log: $log" >&2
    exit 1
  fi
  echo "$if_hash" > "$STAMPS/interfaces"
  say "bfp_interfaces built and installed ($(elapsed "$t"))"
elif ! verify 2>/dev/null; then
  echo "setup-ros: installed bfp_interfaces no longer imports; rerun with --force" >&2
  exit 1
fi

say "ready: $VENV ($(elapsed "$t_start") in all)"
