#!/usr/bin/env bash
# Installs the Debian packages, builds, and runs the main job on the default scene.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset release
cmake --build build -j2 --target furrow
./build/furrow "$@"
