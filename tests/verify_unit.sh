#!/usr/bin/env bash
# Checks the configured uvdar-rx.service with systemd-analyze, offline:
#  - verify: no unknown keys, no errors. The unit's ExecStart= binary is pointed at the
#    build's daemon first, since the daemon is not installed on the test machine;
#  - security: the overall exposure level is at most $max_exposure (systemd-analyze's
#    --threshold counts in tenths), so a hardening line dropped from the unit turns this red.
set -euo pipefail
unit_src=$1
daemon_bin=$2
max_exposure=${3:-2.5}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
sed -E "s|^(ExecStart(Pre)?=)[^ ]*/uvdar-rx|\1$daemon_bin|" "$unit_src" > "$dir/uvdar-rx.service"
out=$(systemd-analyze verify "$dir/uvdar-rx.service" 2>&1 || true)
echo "$out"
if echo "$out" | grep -E "Unknown key|Unknown section|Failed|failed|Invalid|is not executable|fatal|bad unit|Neither a valid" >/dev/null; then
  echo "systemd-analyze verify found problems in $unit_src" >&2
  exit 1
fi
threshold=$(awk -v x="$max_exposure" 'BEGIN { printf "%d", x * 10 + 0.5 }')
if ! security=$(systemd-analyze security --offline=yes --threshold="$threshold" "$dir/uvdar-rx.service" 2>&1); then
  echo "$security" | grep -E "✗|Overall" >&2 || echo "$security" >&2
  echo "systemd-analyze security: the exposure of $unit_src is above $max_exposure (lines marked ✗ above cost points)" >&2
  exit 1
fi
echo "$security" | grep "Overall exposure"
