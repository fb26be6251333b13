#!/usr/bin/env bash
# Points per hour of `furrow sweep -j 1` against `-j 2` on a small spec: the default scene (1500 grains,
# L = 100 d) on one prepared bed, four blade angles, each point run.total_time = T (default 10).
# The bed is prepared once before timing, so both sweeps time only their points.
# Usage: bench/sweep_jobs.sh [FURROW_BINARY] [T]     (writes into bench-sweep/ in the current folder)
set -euo pipefail
furrow=${1:-build/furrow}
total_time=${2:-10}
here=$(cd "$(dirname "$0")/.." && pwd)
work=$(pwd)/bench-sweep
rm -rf "$work"
mkdir -p "$work"
"$furrow" prepare "$here/assets/scenes/default.toml" -o "$work/bed.state" -q
cat >"$work/spec.toml" <<EOF
scene = "$here/assets/scenes/default.toml"
[set]
run.total_time = $total_time
run.snapshot_interval = 0
bed.file = "$work/bed.state"
[grid]
plow.angle = [30, 45, 60, 75]
EOF
rate() {  # jobs -> points per hour (wall), and the CPU seconds (user + sys of the sweep and its points) per point
    local start end cpu
    start=$(date +%s.%N)
    cpu=$( { TIMEFORMAT='%U %S'; time "$furrow" sweep "$work/spec.toml" -o "$work/j$1" -j "$1" -q; } 2>&1 | tail -1)
    end=$(date +%s.%N)
    python3 -c "u, s = map(float, '$cpu'.split()); print(f'{4 * 3600 / ($end - $start):.1f} points/h ({$end - $start:.1f} s for 4 points), CPU {(u + s) / 4:.1f} s per point')"
}
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "commit: $(git -C "$here" rev-parse --short=12 HEAD) (binary: $("$furrow" --version 2>&1 | head -1))"
echo "-j 1: $(rate 1)"
echo "-j 2: $(rate 2)"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
# Both sweeps end with the same points (same state hashes): the thread count does not change results.
diff <(grep -o '"state_hash": "[0-9a-f]*"' "$work/j1/sweep.json") <(grep -o '"state_hash": "[0-9a-f]*"' "$work/j2/sweep.json") \
    && echo "state hashes: -j 1 and -j 2 identical"
