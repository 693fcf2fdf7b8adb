#!/usr/bin/env bash
# Builds the libFuzzer targets (the fuzz preset: clang, ASan + UBSan) and runs each for a
# bounded time, starting from the seed corpus in fuzz/corpus/<target>/. Fails on any crash,
# leak, sanitizer report or timeout; prints the executions per target.
#   UVDAR_FUZZ_SECONDS=60 tools/fuzz.sh          # time per target (default 30)
#   UVDAR_FUZZ_TARGETS="config pgm" tools/fuzz.sh  # a subset (names without fuzz_)
# Crash inputs are kept in build/fuzz/artifacts/; add each, once fixed, to the seed corpus.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${UVDAR_FUZZ_SECONDS:-30}
targets=${UVDAR_FUZZ_TARGETS:-"datagram_daemon datagram_client config frames_csv pgm sequence ocamcalib"}

echo "=== fuzz: configure and build (preset fuzz)" >&2
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz

# The file-format targets write one file per input: tmpfs keeps them fast (x20 here).
if [ -z "${TMPDIR:-}" ] && [ -d /dev/shm ] && [ -w /dev/shm ]; then export TMPDIR=/dev/shm; fi
work=build/fuzz/run
artifacts=build/fuzz/artifacts
mkdir -p "$artifacts"
failed=()
summary=()
for t in $targets; do
  bin=build/fuzz/fuzz/fuzz_$t
  seeds=fuzz/corpus/$t
  [ -x "$bin" ] || { echo "fuzz: no target $bin" >&2; exit 2; }
  [ -d "$seeds" ] || { echo "fuzz: no seed corpus $seeds" >&2; exit 2; }
  # New inputs go to a scratch corpus, never into the repository's seeds.
  rm -rf "$work/$t"
  mkdir -p "$work/$t"
  log=$work/$t.log
  # A dictionary of the format's tokens, where there is one (fuzz/dict/).
  dict=()
  case $t in
    datagram_*) dict=(-dict=fuzz/dict/datagram.dict) ;;
    *) [ -f "fuzz/dict/$t.dict" ] && dict=(-dict="fuzz/dict/$t.dict") ;;
  esac
  echo "=== fuzz: $t for ${seconds} s" >&2
  rc=0
  ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 -max_len=8192 -print_final_stats=1 \
    -artifact_prefix="$artifacts/$t-" "${dict[@]}" "$work/$t" "$seeds" >"$log" 2>&1 || rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  if [ "$rc" -ne 0 ]; then
    failed+=("$t")
    summary+=("$(printf '%-16s %12s executions  FAILED (exit %d, log %s)' "$t" "${execs:-?}" "$rc" "$log")")
    grep -E "ERROR|SUMMARY|Test unit written|runtime error" "$log" | head -20 >&2 || true
  else
    summary+=("$(printf '%-16s %12s executions  0 crashes' "$t" "${execs:-?}")")
  fi
done
echo "=== fuzz: ${seconds} s per target" >&2
printf '%s\n' "${summary[@]}"
if [ ${#failed[@]} -ne 0 ]; then
  echo "fuzz: FAILED: ${failed[*]} (inputs in $artifacts/)" >&2
  exit 1
fi
