#!/usr/bin/env bash
# Runs the test suite with a CPU hog on every core beside it (stress-ng --cpu 2 on the
# project's two-core machines), each test repeated until it fails, up to N runs:
#   tools/stress-test.sh               # release preset, 20 runs of every test
#   UVDAR_STRESS_RUNS=3 UVDAR_STRESS_PRESET=asan tools/stress-test.sh -R Aravis
# Extra arguments go to ctest (e.g. -R to pick tests). A test that passes only on a quiet
# machine is a defect: this is how we find them. Builds the preset first.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup-deps.sh
preset=${UVDAR_STRESS_PRESET:-release}
runs=${UVDAR_STRESS_RUNS:-20}
hogs=${UVDAR_STRESS_CPUS:-$(nproc)}
cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset"
echo "=== preset $preset: every test up to $runs times, beside stress-ng --cpu $hogs" >&2
# In its own process group, killed as a group: a plain kill of stress-ng's pid once left its
# two workers spinning after the script had ended (the next run then had four hogs).
setsid stress-ng --cpu "$hogs" --timeout 0 --quiet &
hog=$!
# Each step may find the group gone already; under set -e a failing kill in the trap made the
# script exit 1 after a green run, so the trap never fails and the exit status stays ctest's.
trap 'kill -TERM -- "-$hog" 2>/dev/null || true; sleep 1; kill -KILL -- "-$hog" 2>/dev/null || true; wait "$hog" 2>/dev/null || true' EXIT
ctest --preset "$preset" -j2 --repeat "until-fail:$runs" "$@"
