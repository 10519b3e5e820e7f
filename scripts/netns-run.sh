#!/usr/bin/env bash
# Runs a command inside a private network namespace that has only loopback,
# so DDS discovery and data can never leave this machine (nor meet another
# test's participants), with the ROS 2 environment the tests expect:
#   ROS_DOMAIN_ID                   --domain N, else $ROS_DOMAIN_ID, else 42
#   ROS_AUTOMATIC_DISCOVERY_RANGE   LOCALHOST
#   ROS_DISTRO                      kilted (unless set)
#   RMW_IMPLEMENTATION              rmw_fastrtps_cpp (unless set)
#   FASTDDS_DEFAULT_PROFILES_FILE   scripts/fastdds-profile.xml (unless set):
#                                   100 ms writer heartbeat
#   BFP_NETNS                       the namespace id (a nested netns-run.sh
#                                   reuses the namespace)
# Loopback is brought up with multicast on and a 224.0.0.0/4 route, so both
# multicast and unicast discovery work inside.
#
# Usage: scripts/netns-run.sh [--domain N] [--new] [--] COMMAND [ARGS...]
#   --new   make a fresh namespace even when already inside one
# The command replaces this script (same pid: signals reach it directly);
# its exit status is the script's. Needs root, or unprivileged user
# namespaces (then it runs as a mapped root inside).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
domain=""
new=0
while [ $# -gt 0 ]; do
  case "$1" in
    --domain) domain="${2:?--domain needs a number}"; shift 2 ;;
    --domain=*) domain="${1#--domain=}"; shift ;;
    --new) new=1; shift ;;
    --) shift; break ;;
    -h|--help) sed -n '2,24p' "$0"; exit 0 ;;
    -*) echo "netns-run.sh: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
[ $# -gt 0 ] || { echo "usage: netns-run.sh [--domain N] [--new] [--] COMMAND [ARGS...]" >&2; exit 2; }
if [ -n "$domain" ]; then
  export ROS_DOMAIN_ID="$domain"
fi
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
case "$ROS_DOMAIN_ID" in
  ''|*[!0-9]*) echo "netns-run.sh: ROS_DOMAIN_ID must be a number, got '$ROS_DOMAIN_ID'" >&2; exit 2 ;;
esac
if [ "$ROS_DOMAIN_ID" -gt 232 ]; then
  echo "netns-run.sh: ROS_DOMAIN_ID $ROS_DOMAIN_ID is out of range (0..232)" >&2; exit 2
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DISTRO="${ROS_DISTRO:-kilted}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export FASTDDS_DEFAULT_PROFILES_FILE="${FASTDDS_DEFAULT_PROFILES_FILE:-$here/fastdds-profile.xml}"

# Already in a namespace made by this script: just run. BFP_NETNS holds the
# namespace's id, so a stale or copied variable outside it does not count.
if [ "$new" = 0 ] && [ "${_BFP_NETNS_SETUP:-}" != 1 ] && [ -n "${BFP_NETNS:-}" ] &&
   [ "$BFP_NETNS" = "$(readlink /proc/self/ns/net 2>/dev/null)" ]; then
  exec "$@"
fi

if [ "${_BFP_NETNS_SETUP:-}" != 1 ]; then
  for tool in unshare ip; do
    command -v "$tool" >/dev/null 2>&1 || {
      echo "netns-run.sh: '$tool' not found (run scripts/setup-ros.sh, or apt-get install util-linux iproute2)" >&2
      exit 1
    }
  done
  userns=()
  [ "$(id -u)" = 0 ] || userns=(--user --map-root-user)
  export _BFP_NETNS_SETUP=1
  exec unshare "${userns[@]}" --net -- "$here/$(basename "${BASH_SOURCE[0]}")" -- "$@"
fi

# Inside the new namespace: loopback only.
unset _BFP_NETNS_SETUP
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo 2>/dev/null || true
if ip -o link show | grep -qv ': lo:'; then
  echo "netns-run.sh: the namespace has interfaces other than lo; refusing" >&2
  ip -o link show >&2
  exit 1
fi
BFP_NETNS="$(readlink /proc/self/ns/net)"
export BFP_NETNS
exec "$@"
