#!/usr/bin/env bash
# Installs the client library (component dev) from a build tree into a temporary prefix and
# builds examples/ against it the two ways an application would: CMake's
# find_package(uvdar CONFIG) and pkg-config. Then runs both builds against the real daemon
# (its embedded fake scene) and expects decoded IDs from each.
#   installed_client_test.sh BUILD_DIR EXAMPLES_DIR CMAKE CXX [CXXFLAGS]
# CXXFLAGS: the build's own flags (a sanitizer build's library needs its runtime).
set -euo pipefail
build=$1 examples=$2 cmake=$3 cxx=$4 cxxflags=${5:-}
tmp=$(mktemp -d)
daemon_pid=
cleanup() {
  [[ -n $daemon_pid ]] && kill "$daemon_pid" 2>/dev/null && wait "$daemon_pid" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
prefix=$tmp/prefix

"$cmake" --install "$build" --prefix "$prefix" --component dev
# The dev component is the library's files only: nothing of the daemon.
if find "$prefix" -path '*/bin/*' -o -name '*.service' -o -name '*.toml' | grep .; then
  echo "component dev installed daemon files (above)" >&2
  exit 1
fi

echo "== find_package(uvdar CONFIG) against $prefix"
"$cmake" -S "$examples" -B "$tmp/cmake-build" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_CXX_FLAGS="$cxxflags" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF
found=$(sed -n 's/^uvdar_DIR:PATH=//p' "$tmp/cmake-build/CMakeCache.txt")
case $found in
  "$prefix"/*) echo "uvdar_DIR=$found" ;;
  *) echo "find_package found uvdar at '$found', not in the temporary prefix $prefix" >&2; exit 1 ;;
esac
"$cmake" --build "$tmp/cmake-build"

echo "== pkg-config uvdar against $prefix"
pc=$(find "$prefix" -name uvdar.pc)
[[ -n $pc ]] || { echo "no uvdar.pc under $prefix" >&2; exit 1; }
# The prefix's directory first (its uvdar.pc wins), then the system's: uvdar.pc requires
# libsodium (the static library seals datagrams with it), whose .pc is the system's.
pc_dirs=$(dirname "$pc"):$(pkg-config --variable pc_path pkg-config)
found_pc=$(PKG_CONFIG_PATH=$(dirname "$pc") PKG_CONFIG_LIBDIR=$pc_dirs pkg-config --variable pcfiledir uvdar)
[[ $found_pc == "$(dirname "$pc")" ]] || { echo "pkg-config found uvdar in '$found_pc', not in $prefix" >&2; exit 1; }
cflags=$(PKG_CONFIG_PATH=$(dirname "$pc") PKG_CONFIG_LIBDIR=$pc_dirs pkg-config --cflags uvdar)
libs=$(PKG_CONFIG_PATH=$(dirname "$pc") PKG_CONFIG_LIBDIR=$pc_dirs pkg-config --libs uvdar)
echo "cflags: $cflags"
echo "libs:   $libs"
# shellcheck disable=SC2086  # pkg-config output is a list of flags
"$cxx" $cxxflags $cflags "$examples/first_client.cpp" $libs -o "$tmp/first_client_pc"

echo "== both builds against the real daemon"
daemon=$build/daemon/uvdar-rx
for attempt in 1 2 3 4 5; do
  port=$((20000 + RANDOM % 30000))
  # The embedded default scene (a fake camera watching two drones) on a port of our own.
  { printf '[network]\nbind = "127.0.0.1"\nport = %d\n' "$port"; "$daemon" --print-default-config; } > "$tmp/daemon.toml"
  "$daemon" --config "$tmp/daemon.toml" > "$tmp/daemon.log" 2>&1 &
  daemon_pid=$!
  for _ in $(seq 100); do
    grep -q "serving protocol" "$tmp/daemon.log" && break
    kill -0 "$daemon_pid" 2>/dev/null || break
    sleep 0.1
  done
  grep -q "serving protocol" "$tmp/daemon.log" && break
  cat "$tmp/daemon.log"
  kill "$daemon_pid" 2>/dev/null; wait "$daemon_pid" 2>/dev/null || true
  daemon_pid=
  echo "daemon did not start on port $port (attempt $attempt)" >&2
done
[[ -n $daemon_pid ]] || exit 1
for client in "$tmp/cmake-build/first_client" "$tmp/first_client_pc"; do
  # The fake scene shows four LEDs (IDs 0, 2, 4, 6); each client must decode all four.
  if ! out=$("$client" 127.0.0.1 "$port" 4); then
    echo "$out"; echo "$client decoded no ID from the daemon" >&2; cat "$tmp/daemon.log" >&2; exit 1
  fi
  echo "$out" | tail -n 2
  echo "$out" | grep -q "^4 distinct IDs" || { echo "$client saw fewer than 4 IDs" >&2; exit 1; }
done
echo "installed client library: OK (CMake and pkg-config)"
