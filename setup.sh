#!/usr/bin/env bash
# Installs the system packages angioscope and its tests need on Debian/Ubuntu, then checks
# the Rust toolchain. Safe to run again. Needs root or sudo for apt-get.
#   pkg-config, libudev-dev   gamepads (gilrs) in the explorer
#   mesa-vulkan-drivers, libvulkan1, xvfb   CPU Vulkan (lavapipe) and a virtual display, so
#                             GPU code is tested for real on machines without a GPU
#   ffmpeg                    MP4 and WebM recordings (`record`), and ffprobe for their tests
set -euo pipefail

packages=(pkg-config libudev-dev mesa-vulkan-drivers libvulkan1 xvfb ffmpeg)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" -eq 0 ]; then sudo=""; else sudo="sudo"; fi
  echo "setup: installing ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

command -v cargo >/dev/null || { echo "setup: cargo not found; install Rust from rustup.rs" >&2; exit 1; }
echo "setup: system packages ready; $(cargo --version)"
