#!/usr/bin/env bash
# Runs every test: installs what is missing, builds the release preset and runs its suite,
# the same suite under AddressSanitizer + UndefinedBehaviorSanitizer, the in-process suites
# under ThreadSanitizer, then each libFuzzer target for a bounded time (tools/fuzz.sh).
# Every stage runs even when an earlier one failed (a red release suite must not hide what
# ASan would say); the script fails if any did.
#   UVDAR_TEST_PRESETS="release" tools/test.sh   # a subset of: release asan tsan fuzz
set -uo pipefail
cd "$(dirname "$0")/.."
tools/setup-deps.sh || exit 1
stages=${UVDAR_TEST_PRESETS:-"release asan tsan fuzz"}
# Under TSan (5-15x slower) the tests that run the real daemon on a rendering 60 Hz fake
# camera, the bench and the container boot measure timing TSan distorts, not races. The
# rest (protocol, pipeline threads, rings, mailbox, detector, tracker, drivers over their
# seams, Aravis against its fake cameras) must be race-free; races with a GLib or Aravis
# frame are suppressed, with the reason, in tests/sanitizers/tsan.supp. The clients' end-to-end
# tests (Python, ROS, Wireshark) run the daemon on that fake camera too, and ROS' own
# libraries are not instrumented.
tsan_exclude='^(AravisDaemon|DaemonIntegration|DaemonReplayDeterminism|DaemonWatchdog|Allocation|BadInput|Bench|Systemd|InstalledClient|RosBridge|WiresharkDissector|PythonClient|WebLiveView|WebChromium)\.'
failed=()
for stage in $stages; do
  echo "=== $stage: configure and build" >&2
  if [ "$stage" = fuzz ]; then
    tools/fuzz.sh || failed+=("$stage")
    continue
  fi
  if ! { cmake --preset "$stage" >/dev/null && cmake --build --preset "$stage"; }; then
    failed+=("$stage (build)")
    continue
  fi
  echo "=== $stage: tests" >&2
  extra=()
  [ "$stage" = tsan ] && extra=(-E "$tsan_exclude")
  ctest --preset "$stage" -j2 "${extra[@]}" || failed+=("$stage")
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "=== FAILED: ${failed[*]}" >&2
  exit 1
fi
echo "=== all stages passed: $stages" >&2
