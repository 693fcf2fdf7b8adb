#!/bin/sh
# CTest PythonClient.InstallsWithPip: `pip install clients/python` into a fresh venv (offline:
# the build backend, setuptools, comes from the system), then the installed package and its
# `uvdar` command work from another directory. Exit 77 (skipped) without venv, setuptools or wheel.
# usage: pip_install_test.sh PYTHON SOURCE_DIR
set -eu
python=$1
src=$2
if ! "$python" -c 'import venv, ensurepip, setuptools, wheel' 2>/dev/null; then
  echo "skipped: $python lacks venv, ensurepip, setuptools or wheel (Debian: python3-venv python3-setuptools python3-wheel)"
  exit 77
fi
work=$(mktemp -d /tmp/uvdar-pip-XXXXXX)
trap 'rm -rf "$work"' EXIT
# A copy: pip builds in the source tree (build/, *.egg-info), which is not ours to write.
cp -r "$src" "$work/src"
rm -rf "$work/src/build" "$work/src"/*.egg-info
"$python" -m venv --system-site-packages "$work/venv"
"$work/venv/bin/python" -m pip install --quiet --no-index --no-build-isolation --no-deps "$work/src"
cd "$work"
rm -rf "$work/src"  # the installed copy must stand alone
where=$("$work/venv/bin/python" -c 'import uvdar, uvdar.aio, uvdar.wire; print(uvdar.__file__)')
case "$where" in
  "$work/venv/"*) echo "installed: $where" ;;
  *) echo "uvdar imported from $where, not from the venv"; exit 1 ;;
esac
"$work/venv/bin/python" -m uvdar listen --help | grep -q -- '--json'
"$work/venv/bin/uvdar" listen --help | grep -q -- '--multicast'
echo "pip install, python -m uvdar and the uvdar command work"
