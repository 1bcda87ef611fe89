#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Idempotent install of every Debian package cdli uses. Prints what it installs, skips the rest.
set -euo pipefail

packages=(
  # toolchain
  make git g++ gcc cmake ninja-build pkg-config ccache clang clang-format clang-tidy libclang-rt-14-dev
  # libraries
  libgtest-dev libgmock-dev googletest libbenchmark-dev libeigen3-dev libyaml-cpp-dev
  cyclonedds-dev cyclonedds-tools libode-dev nlohmann-json3-dev rt-tests libssl-dev
  # tools the tests and reports use
  gnuplot-nox can-utils iproute2 python3 bc
  # the dashboard: its HTTP library, Node for the page's bundle (npm ci pulls three, esbuild and
  # playwright-core from the npm registry once), and the browser its tests drive
  libcpp-httplib-dev nodejs chromium
  # the SocketCAN VM: qemu under TCG, Debian's own kernel with the CAN modules, busybox as init
  qemu-system-x86 linux-image-amd64 busybox-static cpio
  # the reel board: the ARM toolchain, QEMU for Cortex-M4 tests, flashing tools
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm openocd stlink-tools
)

# npm: Debian's package, unless the installed nodejs already brings it (NodeSource's does).
command -v npm >/dev/null 2>&1 || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} Debian packages already installed"
  exit 0
fi

echo "setup: installing ${missing[*]}"
if [ "$(id -u)" -eq 0 ]; then
  sudo=()
elif command -v sudo >/dev/null 2>&1; then
  sudo=(sudo)
else
  echo "setup: need root or sudo to install: ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq || echo "setup: apt-get update failed; trying the cached package lists" >&2
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
