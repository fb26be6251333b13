#!/usr/bin/env bash
# Installs the Debian packages, builds everything with warnings as errors, runs the scene
# and state fuzzers for FURROW_FUZZ_SECONDS each (default 60; 0 skips them) from the corpus in fuzz/corpus, then every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset ci
cmake --build build -j2
fuzz_seconds=${FURROW_FUZZ_SECONDS:-60}
if [ "$fuzz_seconds" != 0 ]; then bash scripts/fuzz.sh "$fuzz_seconds" scene state; fi
ctest --test-dir build --output-on-failure -j2 --timeout 600
