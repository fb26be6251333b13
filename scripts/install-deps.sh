#!/usr/bin/env bash
# Installs the Debian 12 packages furrow needs to build and test. Run as root.
# Usage: scripts/install-deps.sh [--all]   (the app's packages are in the core set; --all adds nothing now)
set -euo pipefail
core=(build-essential cmake ninja-build pkg-config git
      libgtest-dev libgmock-dev libbenchmark-dev
      libtomlplusplus-dev libcli11-dev libeigen3-dev   # scene files, the command line, least-squares fits
      libosmesa6-dev libgl-dev libstb-dev libisal-dev ffmpeg   # the renderer, furrow render and its tests (OSMesa, PNG, H.264)
      libsdl2-dev libimgui-dev xvfb xauth          # the app (SDL2 + Dear ImGui) and its test under Xvfb
      clang libclang-rt-dev                         # the libFuzzer targets (cmake --preset fuzz, scripts/fuzz.sh)
      strace                                        # the kill-at-every-checkpoint-syscall test (fault injection)
      slurm-wlm munge                               # furrow sweep --slurm's test: a one-node Slurm (tests/slurm_sweep.sh)
      python3-vtk9)                                 # ParaView's readers (VTK's) read the .vti/.vtp/.pvd in a test
extra=()
pkgs=("${core[@]}")
if [ "${1:-}" = "--all" ]; then pkgs+=("${extra[@]}"); fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
echo "furrow: build dependencies present (${#pkgs[@]} packages)"
