#!/usr/bin/env bash
# furrow vs LAMMPS on the same plowed paper bed, one core each, measured alternately in one run.
#
#   bench/compare_lammps.sh            (env: BUILD, STATE, STEPS, WARMUP, REPEATS, LMP, WORK, PRECISION)
#
# Builds nothing. Expects in $BUILD (default ./build): bench/furrow_export_lammps and
# bench/furrow_lammps_compare, e.g.
#   cmake -S . -B build-lmp -G Ninja -DCMAKE_BUILD_TYPE=Release -DFURROW_BUILD_TESTS=OFF
#   cmake --build build-lmp --target furrow_export_lammps furrow_lammps_compare
#   BUILD=build-lmp STATE=build/bench-cache/paper_plow.state bench/compare_lammps.sh
# To time a commit rather than a work tree shared with others, build a clean export of it:
#   git archive C | tar -x -C build-lmp/src && git rev-parse --short C > build-lmp/src/SOURCE_COMMIT
#   cmake -S build-lmp/src -B build-lmp/clean ... && BUILD=build-lmp/clean bench/compare_lammps.sh
# and LAMMPS from Debian (not in scripts/install-deps.sh, only this benchmark needs it):
#   apt-get install -y lammps        # binary: lmp, needs the GRANULAR package (lmp -h)
# STATE is a furrow state of the paper scene with the plow (furrow_bench writes one to
# bench-cache/paper_plow.state). Both codes start from it; see bench/RESULTS.md, "LAMMPS comparison".
# PRECISION=float runs furrow's float kernel ([numerics] precision) against LAMMPS's double one.
# furrow's pair kernel is AVX-512 where the CPU has it (furrow/simd.h); FURROW_SIMD=avx2 in the environment
# times the AVX2 one (each furrow line names the kernel that ran).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$(cd "${BUILD:-$ROOT/build}" && pwd)
STATE=${STATE:-$BUILD/bench-cache/paper_plow.state}
STEPS=${STEPS:-2000}
WARMUP=${WARMUP:-200}
REPEATS=${REPEATS:-3}
LMP=${LMP:-lmp}
WORK=${WORK:-$BUILD/lammps-compare}
PRECISION=${PRECISION:-double}
export OMP_NUM_THREADS=1

for tool in furrow_export_lammps furrow_lammps_compare; do
    [[ -x $BUILD/bench/$tool ]] || { echo "compare_lammps: $BUILD/bench/$tool missing (build it first)" >&2; exit 1; }
done
[[ -f $STATE ]] || { echo "compare_lammps: no state $STATE (run furrow_bench once to prepare it)" >&2; exit 1; }
command -v "$LMP" >/dev/null || { echo "compare_lammps: $LMP not found (apt-get install -y lammps)" >&2; exit 1; }
"$LMP" -h | grep GRANULAR >/dev/null || { echo "compare_lammps: $LMP has no GRANULAR package" >&2; exit 1; }

mkdir -p "$WORK"
"$BUILD/bench/furrow_export_lammps" "$STATE" "$WORK/plow_bed.data" "$WORK/plow_bed.params"
GRAINS=$(awk '$2 == 1 && NF == 7 { n++ } END { print n }' "$WORK/plow_bed.data")

echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), nproc $(env -u OMP_NUM_THREADS nproc)"
echo "date:    $(date -u '+%Y-%m-%d %H:%M:%S UTC')"
# What the furrow binaries were built from: the build's source folder, a git checkout (commit, and
# whether engine/ or io/ differ from it) or an export carrying a SOURCE_COMMIT file (git archive).
SRC=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$BUILD/CMakeCache.txt")
if [[ -f $SRC/SOURCE_COMMIT ]]; then
    source="$(cat "$SRC/SOURCE_COMMIT") (clean export in $SRC)"
elif [[ $(git -C "$SRC" rev-parse --show-toplevel 2>/dev/null) == "$(cd "$SRC" && pwd -P)" ]]; then
    source="$(git -C "$SRC" rev-parse --short HEAD)$(git -C "$SRC" diff --quiet HEAD -- engine io ||
        echo " + uncommitted engine/io changes: $(git -C "$SRC" diff --stat HEAD -- engine io | tail -1)")"
else
    source="$SRC (unknown commit)"
fi
echo "furrow:  built from $source"
echo "lammps:  $("$LMP" -h | sed -n 's/^Large-scale Atomic\/Molecular Massively Parallel Simulator - //p') ($(dpkg-query -W -f '${Version}' lammps 2>/dev/null || echo '?'))"
echo "load before: $(uptime | sed 's/.*load average: //')"
echo "steps: $STEPS timed after $WARMUP warm-up, $GRAINS grains counted, $REPEATS x (LAMMPS, furrow $PRECISION)"

lmpRates=() lmpCpuRates=() furRates=() furCpuRates=()
for ((i = 1; i <= REPEATS; i++)); do
    (cd "$WORK" && "$LMP" -in "$ROOT/bench/lammps/in.plow_bed" -var data plow_bed.data -var params plow_bed.params \
        -var nsteps "$STEPS" -var nwarm "$WARMUP" -log none -screen "lammps_$i.out" >/dev/null)
    read -r loop nsteps cpuUse builds < <(awk '/^Loop time of/ { t = $4; n = $9 } /% CPU use/ { c = $1 }
        /^Neighbor list builds/ { b = $5 } END { sub("%", "", c); print t, n, c, b }' "$WORK/lammps_$i.out")
    [[ $nsteps == "$STEPS" ]] || { echo "compare_lammps: LAMMPS run $i did not finish (see $WORK/lammps_$i.out)" >&2; exit 1; }
    blade=$(awk -v n="$((WARMUP + STEPS))" '$1 == n && NF == 5 { printf "drag %.2f lift %.2f", -$4, $5 }' "$WORK/lammps_$i.out")
    lmpRates+=("$(awk -v g="$GRAINS" -v n="$nsteps" -v t="$loop" 'BEGIN { printf "%.6g", g * n / t }')")
    lmpCpuRates+=("$(awk -v g="$GRAINS" -v n="$nsteps" -v t="$loop" -v c="$cpuUse" 'BEGIN { printf "%.6g", g * n / (t * c / 100) }')")
    echo "  LAMMPS run $i: loop time $loop s, ${cpuUse}% CPU, ${lmpRates[-1]} particle-steps/s, ${lmpCpuRates[-1]} per cpu-second, $builds list builds, $blade"

    line=$("$BUILD/bench/furrow_lammps_compare" "$STATE" "$STEPS" "$WARMUP" 1 "$PRECISION")
    furRates+=("$(sed -n 's/.* s cpu, \([^ ]*\) particle-steps\/s.*/\1/p' <<<"$line")")
    furCpuRates+=("$(sed -n 's/.* particle-steps\/s, \([^ ]*\) per cpu-second.*/\1/p' <<<"$line")")
    echo "  furrow run $i: ${line#furrow: }"
done

median() { printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
lmpMedian=$(median "${lmpRates[@]}") furMedian=$(median "${furRates[@]}")
lmpCpuMedian=$(median "${lmpCpuRates[@]}") furCpuMedian=$(median "${furCpuRates[@]}")
echo "load after:  $(uptime | sed 's/.*load average: //')"
echo "median wall-clock: LAMMPS $lmpMedian, furrow $furMedian particle-steps/s," \
    "furrow/LAMMPS $(awk -v a="$furMedian" -v b="$lmpMedian" 'BEGIN { printf "%.2f", a / b }')"
echo "median cpu-time:   LAMMPS $lmpCpuMedian, furrow $furCpuMedian particle-steps per cpu-second," \
    "furrow/LAMMPS $(awk -v a="$furCpuMedian" -v b="$lmpCpuMedian" 'BEGIN { printf "%.2f", a / b }')"
