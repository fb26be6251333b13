#!/usr/bin/env bash
# Installs the Debian packages, builds everything with warnings as errors, runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset ci
cmake --build build -j2
ctest --test-dir build --output-on-failure -j2 --timeout 600
