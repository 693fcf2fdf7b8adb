#!/usr/bin/env bash
# End-to-end latency of the real daemon on its fake camera, with and without a CPU hog on
# every core (stress-ng --cpu N) and with and without the systemd unit's real-time settings
# (SCHED_FIFO; needs root or CAP_SYS_NICE). The figures docs/reliability.md quotes.
# usage: bench/latency_under_load.sh [build-dir] [frames]   (default build/release, 1800 = 30 s at 60 Hz)
set -euo pipefail
build=${1:-build/release}
frames=${2:-1800}
cmake --build "$build" --target uvdar_latency_probe uvdar-rx >/dev/null
probe=("$build/bench/uvdar_latency_probe" "$build/daemon/uvdar-rx" "$frames" 60)
command -v stress-ng >/dev/null || { echo "stress-ng is missing: run tools/setup-deps.sh" >&2; exit 1; }
cores=$(nproc)
for load in none stress; do
  hog=""
  if [ "$load" = stress ]; then
    setsid stress-ng --cpu "$cores" --quiet &  # its own process group: killed with its workers
    hog=$!
    sleep 1
  fi
  for prio in 0 50; do
    echo "=== load: $([ "$load" = stress ] && echo "stress-ng --cpu $cores" || echo none)"
    "${probe[@]}" "$prio" || echo "(probe failed: SCHED_FIFO needs root or CAP_SYS_NICE)"
  done
  if [ -n "$hog" ]; then kill -- "-$hog"; wait "$hog" 2>/dev/null || true; fi
done
