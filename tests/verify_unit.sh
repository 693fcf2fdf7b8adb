#!/usr/bin/env bash
# Checks systemd/uvdar-rx.service with systemd-analyze (offline): no unknown keys, no
# errors. The unit's /usr/bin paths are pointed at the build's binary first, since the
# daemon is not installed on the test machine.
set -euo pipefail
unit_src=$1
daemon_bin=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
sed "s|/usr/bin/uvdar-rx|$daemon_bin|g" "$unit_src" > "$dir/uvdar-rx.service"
out=$(systemd-analyze verify "$dir/uvdar-rx.service" 2>&1 || true)
echo "$out"
if echo "$out" | grep -E "Unknown key|Unknown section|Failed|failed|Invalid|is not executable|fatal|bad unit|Neither a valid" >/dev/null; then
  echo "systemd-analyze found problems in $unit_src" >&2
  exit 1
fi
