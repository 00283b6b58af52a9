#!/usr/bin/env bash
# Installs every build and test dependency of ibr from Debian bookworm packages.
# Idempotent: packages already present are skipped, and apt is only updated when
# something is missing. Run as root (CI and the Quick start do).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libabsl-dev libssl-dev zlib1g-dev
  libeigen3-dev libopencv-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libgoogle-glog-dev libgflags-dev nginx-light
  # The viewer's window (GLFW, OpenGL, Dear ImGui); its test runs it under Xvfb
  # with Mesa's software OpenGL and drives it with xdotool.
  libglfw3-dev libimgui-dev libgl-dev libgl1-mesa-dri xvfb xauth xdotool
  libhiredis-dev redis-server  # the tracker's Redis store (--store redis://...) and its tests
  ffmpeg  # ffprobe: the tests check that videos are H.264 (OpenCV encodes through libavcodec)
  python3  # tests/docs/docs_check.py: the docs against the tree and the binary
)
# `make fuzz` (tools/install-deps.sh --fuzz): clang, its libFuzzer and
# sanitizer runtimes, and its OpenMP; the main build does not use them.
if [ "${1:-}" = "--fuzz" ]; then
  packages+=(clang libclang-rt-dev libomp-dev)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing packages: ${missing[*]}" >&2
  echo "install-deps: run as root (or with sudo) to install them" >&2
  exit 1
fi

echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends "${missing[@]}"
