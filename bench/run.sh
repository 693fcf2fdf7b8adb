#!/usr/bin/env bash
# Runs every benchmark with repetitions and prints medians (what docs/performance.md quotes).
# usage: bench/run.sh [build-dir]   (default build/release; configure with the release preset)
set -euo pipefail
build=${1:-build/release}
cmake --build "$build" --target uvdar_detector_bench uvdar_latency_probe uvdar-rx
"$build/bench/uvdar_detector_bench" --benchmark_repetitions=7 --benchmark_report_aggregates_only=true \
  --benchmark_filter='.*' 2>/dev/null | grep -E "median|^Benchmark|^-|CPU|Run on" || true
"$build/bench/uvdar_latency_probe" "$build/daemon/uvdar-rx" 600 60
