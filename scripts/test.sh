#!/usr/bin/env bash
# Runs every test of bfp_force on a fresh machine: installs what the tests
# need (Debian packages, the Rust build, a Python venv with the pinned ROS 2
# wheels and the bfp_interfaces package built into it, the Python package
# bfp_force built and installed into it), then runs the Rust tests, the
# Python package's tests and the real rclpy tests, the latter inside a private network
# namespace with only loopback. Idempotent: a second run reuses the venv.
set -euo pipefail
cd "$(dirname "$0")/.."

say() { printf '\n== %s\n' "$*"; }

say "system packages"
need=()
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || need+=(fonts-dejavu-core)
command -v ip >/dev/null 2>&1 || need+=(iproute2)
command -v unshare >/dev/null 2>&1 || need+=(util-linux)
# The `security` feature's build: OpenSSL through its crate.
command -v pkg-config >/dev/null 2>&1 || need+=(pkg-config)
[ -f /usr/include/openssl/ssl.h ] || need+=(libssl-dev)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
  else
    echo "missing Debian packages: ${need[*]} (run as root to install them)" >&2
  fi
fi

say "format and lints"
cargo fmt --all -- --check
cargo clippy --release --all-targets -- -D warnings
# The Python package's extension crate (a workspace member: python/).
cargo clippy --release -p bfp_force_py -- -D warnings

say "Rust build and tests"
cargo build --release --all-targets
cargo test --release

if [ -d tests/rclpy ]; then
  # The binaries as the rclpy harness builds them: without the dev-dependency
  # features that --all-targets unifies in, so this is a second build of the
  # library, and it must not happen inside a test's deadline.
  say "node binaries for the rclpy tests"
  cargo build --release --bin bfp_force_node --bin bfp
  say "ROS 2 venv and interface package"
  scripts/setup-ros.sh --quiet
  # Into the same venv: the rclpy tests take their expected forces from it.
  say "Python package bfp_force (python/) into the venv"
  scripts/setup-python.sh --quiet
  say "Python package tests"
  BFP_BIN_DIR=target/release .venv/bin/python -m pytest tests/python -q -p no:cacheprovider
  say "rclpy tests (private network namespace)"
  scripts/netns-run.sh -- .venv/bin/python -m pytest tests/rclpy -q -p no:cacheprovider
fi

# DDS-Security (the `security` feature): a second build of the node and
# `bfp` with rustdds's security plugins, then the secured tests in a private
# network namespace (domains 100-110). After the rclpy tests, since this
# build replaces target/release/bfp_force_node and bfp.
say "DDS-Security: lints, build and tests (feature security)"
cargo clippy --release --all-targets --features security -- -D warnings
scripts/netns-run.sh --domain 100 -- cargo test --release --features security --test security
