#!/usr/bin/env bash
# furrow — the app's frame rate with each heatmap (and with streamlines) on the default scene, under Xvfb
# (Mesa llvmpipe), from one prepared bed: `furrow gui --until-time T --field F`, the report's frames/s and
# steps/s, REPEATS times each, interleaved. Records the machine's load average next to each line: run it
# once on a quiet machine and once under load (e.g. while something builds) and put both in RESULTS.md.
#   bash bench/app_fields.sh [BUILD_DIR] [REPEATS] [UNTIL_TIME]
set -euo pipefail
build=${1:-build}
repeats=${2:-2}
until=${3:-3}
furrow="$build/furrow"
work=$(mktemp -d /tmp/furrow-fields-bench.XXXXXX)
trap 'rm -rf "$work"' EXIT
scene=assets/scenes/default.toml
"$furrow" prepare "$scene" -o "$work/bed.state" -q
bed="--set bed.file=\"$work/bed.state\""
views=("none" "--field packing" "--field shear" "--field pressure" "--field dissipation" "--streamlines" "--field pressure --streamlines")
echo "furrow $(git rev-parse --short HEAD 2>/dev/null || echo '?') on $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
for ((r = 1; r <= repeats; r++)); do
    for view in "${views[@]}"; do
        args=$view
        [ "$view" = "none" ] && args=""
        load=$(cut -d' ' -f1 /proc/loadavg)
        eval "xvfb-run -a -s '-screen 0 1920x1080x24' \"$furrow\" gui --size 1600 --until-time $until $bed $args" > "$work/gui.log" 2>&1 || true
        line=$(grep -m1 'with the window open' "$work/gui.log" || echo "failed: $(tail -1 "$work/gui.log")")
        fps=$(sed -n 's/.* \([0-9.]*\) frames\/s$/\1/p' <<< "$line")
        steps=$(sed -n 's/.*with the window open: \([0-9]*\) steps\/s.*/\1/p' <<< "$line")
        printf 'repeat %d | %-30s | load %5s | %6s frames/s | %6s steps/s\n' "$r" "$view" "$load" "${fps:-?}" "${steps:-?}"
    done
done
