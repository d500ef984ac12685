#!/usr/bin/env bash
# Installs the Debian 12 packages Handey builds and tests with. Idempotent: it asks apt only
# for what is missing, so a second run on a ready machine does nothing and needs no network.
set -euo pipefail

packages=(
  build-essential cmake pkg-config ninja-build
  # core
  libeigen3-dev libfcl-dev libccd-dev liboctomap-dev libassimp-dev libqhull-dev
  nlohmann-json3-dev liburdfdom-dev liburdfdom-headers-dev libtinyxml-dev libconsole-bridge-dev
  libopencv-dev libopencv-contrib-dev libompl-dev libyaml-cpp-dev libembree-dev liblzf-dev
  libtbb-dev  # the localizer's task pool (Embree's too)
  libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
  libboost-program-options-dev libboost-dev
  nettle-dev  # SHA-256 of approvals and fingerprints
  libpng-dev  # depth maps (OpenCV's image codecs would pull 140 libraries into every start)
  # ui: Qt 5 + VTK 9.1 (its CMake config also wants MPI and JsonCpp at configure time)
  qtbase5-dev libvtk9-dev libvtk9-qt-dev libjsoncpp-dev mpi-default-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev xvfb xauth libgl1-mesa-dri
  clang-format clang-tidy  # scripts/lint.sh
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: every package is present" >&2
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
