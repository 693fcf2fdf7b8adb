#!/usr/bin/env bash
# The demo: builds uvdar-rx, starts it on its embedded default (a fake camera on a fake
# 60 Hz clock watching two drones at about 6 m and 14 m) and shows what it decodes, live,
# with uvdar-listen. Ctrl-C stops both. Extra arguments go to uvdar-listen (e.g. --json).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup-deps.sh
cmake --preset release >/dev/null
echo "uvdar-rx: building (first time: a few minutes on 2 cores) ..." >&2
cmake --build build/release --target uvdar-rx uvdar-listen
build/release/daemon/uvdar-rx &
daemon=$!
trap 'kill $daemon 2>/dev/null; wait $daemon 2>/dev/null || true' EXIT INT TERM
sleep 0.5
build/release/tools/uvdar-listen "$@"
