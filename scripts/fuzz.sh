#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, `cmake --preset fuzz`) and runs each one for SECONDS (default 60)
# from the corpus kept in fuzz/corpus/NAME. New inputs go to build-fuzz/corpus/NAME (fold the useful
# ones into the repository's corpus with `build-fuzz/fuzz/fuzz_NAME -merge=1 fuzz/corpus/NAME build-fuzz/corpus/NAME`),
# a crashing input to build-fuzz/artifacts/. Exits non-zero on the first crash.
# Usage: scripts/fuzz.sh [SECONDS] [scene|state ...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(scene state)
cmake --preset fuzz >/dev/null
cmake --build build-fuzz -j2 --target "${names[@]/#/fuzz_}"
for name in "${names[@]}"; do
  mkdir -p "build-fuzz/corpus/$name" build-fuzz/artifacts
  options=(-max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -print_final_stats=1
           -artifact_prefix="build-fuzz/artifacts/$name-")
  [ -f "fuzz/$name.dict" ] && options+=(-dict="fuzz/$name.dict")
  echo "fuzz: $name for ${seconds} s"
  log="build-fuzz/fuzz_$name.log"
  if ! "./build-fuzz/fuzz/fuzz_$name" "${options[@]}" "build-fuzz/corpus/$name" "fuzz/corpus/$name" > "$log" 2>&1; then
    grep -v '^#[0-9]' "$log" | tail -80
    echo "fuzz: fuzz_$name failed (the input is in build-fuzz/artifacts/; whole log $log)"
    exit 1
  fi
  grep -E '^(Done|stat::number_of_executed_units|stat::peak_rss)' "$log" || true
done
echo "fuzz: ${names[*]}: no crash in ${seconds} s each"
