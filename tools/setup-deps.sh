#!/usr/bin/env bash
# Installs the Debian 12 packages uvdar-rx builds and tests with (nothing else: every
# library comes from Debian). Idempotent: does nothing when all are present.
set -euo pipefail
packages=(g++ cmake ninja-build pkg-config libaravis-dev aravis-tools libusb-1.0-0-dev libgpiod-dev gpiod
          libopencv-dev libeigen3-dev libspdlog-dev libboost-dev libgtest-dev libgmock-dev libbenchmark-dev
          libsystemd-dev libtomlplusplus-dev libpng-dev libsodium-dev stress-ng
          python3 python3-venv python3-setuptools python3-wheel tshark chromium
          libroscpp-dev libstd-msgs-dev ros-std-msgs libgeometry-msgs-dev ros-geometry-msgs python3-genmsg
          python3-gencpp python3-genpy python3-rospy python3-roslaunch python3-rosparam python3-rostopic
          python3-std-msgs python3-geometry-msgs
          clang libclang-rt-14-dev systemd-container debootstrap dpkg-dev file pkgconf util-linux procps)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "uvdar-rx: installing ${#missing[@]} Debian packages: ${missing[*]}" >&2
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "uvdar-rx: run as root or install sudo" >&2; exit 1; }
  sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
