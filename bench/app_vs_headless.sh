#!/usr/bin/env bash
# furrow — the app's cost to the simulation: the default scene's steps/s headless (furrow run) and with
# the window open under Xvfb (furrow gui, Mesa llvmpipe), interleaved, REPEATS times each; medians.
#   bash bench/app_vs_headless.sh [BUILD_DIR] [REPEATS] [WINDOW_WIDTH]
# Both start from the same prepared bed, so only stepping is timed. Needs xvfb-run.
set -euo pipefail
build=${1:-build}
repeats=${2:-3}
width=${3:-1600}
furrow="$build/furrow"
work=$(mktemp -d /tmp/furrow-app-bench.XXXXXX)
trap 'rm -rf "$work"' EXIT
scene=assets/scenes/default.toml
"$furrow" prepare "$scene" -o "$work/bed.state" -q
bed="--set bed.file=\"$work/bed.state\""

headless() {  # threads -> steps/s over a 15 time-unit run
    rm -rf "$work/run"
    eval "\"$furrow\" run $scene -o \"$work/run\" -q -j $1 $bed --set run.total_time=15 --set fields.enabled=false --set run.snapshot_interval=0" > /dev/null
    python3 -c "import json; r=json.load(open('$work/run/run.json')); s=json.load(open('$work/run/summary.json')); print(f\"{r['end_step']/s['wall_seconds']:.0f}\")"
}
window() {  # extra gui options -> "steps/s frames/s"
    eval "xvfb-run -a -s '-screen 0 1920x1080x24' \"$furrow\" gui --size $width --frames 300 $bed $*" > "$work/gui.log" 2>&1
    sed -n 's/.*with the window open: \([0-9]*\) steps\/s, .* \([0-9.]*\) frames\/s$/\1 \2/p' "$work/gui.log"
}

echo "furrow $(git rev-parse --short HEAD 2>/dev/null || echo '?') on $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1 /proc/loadavg)"
declare -a h1 h2 w1 w2 f1 f2
for ((r = 1; r <= repeats; r++)); do
    h1+=("$(headless 1)")
    h2+=("$(headless 2)")
    read -r s f < <(window "-j 1")
    w1+=("$s"); f1+=("$f")
    read -r s f < <(window "")
    w2+=("$s"); f2+=("$f")
    echo "repeat $r: headless 1 thread ${h1[-1]}, 2 threads ${h2[-1]} steps/s | window -j 1 ${w1[-1]} steps/s at ${f1[-1]} frames/s, window (default: the scene's 2 threads, core sharing) ${w2[-1]} steps/s at ${f2[-1]} frames/s"
done
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR]=$1} END {print (NR % 2) ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2}'; }
mh1=$(median "${h1[@]}"); mh2=$(median "${h2[@]}"); mw1=$(median "${w1[@]}"); mw2=$(median "${w2[@]}")
echo "medians: headless 1 thread $mh1, 2 threads $mh2 steps/s; window -j 1 $mw1 steps/s at $(median "${f1[@]}") frames/s; window (2 threads) $mw2 steps/s at $(median "${f2[@]}") frames/s"
python3 -c "print(f'window -j 1 / headless 1 thread = {$mw1/$mh1:.2f}; window (2 threads) / headless 2 threads = {$mw2/$mh2:.2f}')"
