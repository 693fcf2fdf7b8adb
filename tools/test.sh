#!/usr/bin/env bash
# Runs every test: installs what is missing, builds the release preset and runs its suite,
# then the same suite under AddressSanitizer + UndefinedBehaviorSanitizer.
# UVDAR_TEST_PRESETS="release" limits it (e.g. for a quick local run).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup-deps.sh
presets=${UVDAR_TEST_PRESETS:-"release asan"}
for preset in $presets; do
  echo "=== preset $preset: configure and build" >&2
  cmake --preset "$preset" >/dev/null
  cmake --build --preset "$preset"
  echo "=== preset $preset: tests" >&2
  ctest --preset "$preset" -j2
done
