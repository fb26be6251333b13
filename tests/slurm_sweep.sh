#!/usr/bin/env bash
# furrow sweep on a real Slurm: a one-node cluster (munged, slurmctld, slurmd) started here in a scratch
# folder on free ports, a two-point sweep submitted as the job array `furrow sweep --slurm` writes,
# waited for, collected with `furrow sweep --collect`, and compared with the same sweep run locally
# (identical state hashes). The daemons are stopped at the end. Anything that keeps the cluster from
# working FAILS the test with the daemons' logs: it never skips.
#
# Usage: tests/slurm_sweep.sh FURROW_BINARY SCRATCH_DIR      (as root: slurmd starts the tasks)
# Needs Debian's slurm-wlm and munge (scripts/install-deps.sh).
set -u
furrow=$1
work=$2
pids=()
. "$(dirname "$0")/tiny_scene.sh"

cleanup() {
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null; done
    for pid in "${pids[@]}"; do
        for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$pid" 2>/dev/null
    done
    pids=()
}
fail() {
    echo "FAIL: $*"
    for log in munged.log slurmctld.log slurmd.log; do
        echo "---- $work/$log (last 80 lines)"
        tail -n 80 "$work/$log" 2>/dev/null || echo "(none)"
    done
    for log in "$work"/slurm-out/logs/slurm-*.log; do
        [ -f "$log" ] && { echo "---- $log"; tail -n 40 "$log"; }
    done
    cleanup
    exit 1
}
trap cleanup EXIT

for tool in munged munge slurmctld slurmd sbatch squeue sinfo scontrol; do
    command -v "$tool" >/dev/null || fail "$tool not found: install slurm-wlm and munge (scripts/install-deps.sh)"
done
[ "$(id -u)" = 0 ] || fail "run as root: slurmd must start the array tasks as the submitting user"

rm -rf "$work"
mkdir -p "$work"/{state,spool,slurm-run}
chmod 700 "$work"
work=$(cd "$work" && pwd)

# Free TCP ports (nothing listening on them now).
used=$(ss -Htan | awk '{print $4}' | sed 's/.*://' | sort -u)
free_port() {
    local p
    for p in $(shuf -i 20000-60000 -n 200); do
        if ! grep -qx "$p" <<<"$used" && [ "$p" != "${ctld_port:-}" ]; then echo "$p"; return; fi
    done
    fail "no free port"
}
ctld_port=$(free_port)
slurmd_port=$(free_port)

# munged with its own key and socket.
dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge.key"
socket="$work/munge.socket"
munged --foreground --force --socket="$socket" --key-file="$work/munge.key" --log-file="$work/munged.log" \
    --pid-file="$work/munged.pid" --seed-file="$work/munged.seed" >>"$work/munged.log" 2>&1 &
pids+=($!)
for _ in $(seq 300); do [ -S "$socket" ] && break; sleep 0.1; done
[ -S "$socket" ] || fail "munged did not open its socket $socket"
munge -n -S "$socket" | unmunge -S "$socket" >/dev/null || fail "munge cannot encode and decode a credential"

host=$(hostname -s)
cpus=$(nproc)
export SLURM_CONF="$work/slurm.conf"
cat >"$SLURM_CONF" <<EOF
# A one-node test cluster (tests/slurm_sweep.sh): no cgroups, no accounting.
ClusterName=furrowtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=256 State=UNKNOWN
PartitionName=furrow Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -D -i >>"$work/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D >>"$work/slurmd.log" 2>&1 &
pids+=($!)

# The node is up once sinfo shows it idle (condition, with a generous limit).
deadline=$((SECONDS + 120))
until sinfo -h -N -o '%t' 2>/dev/null | grep -q '^idle'; do
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null || fail "a daemon (pid $pid) exited while starting"; done
    [ $SECONDS -lt $deadline ] || fail "the node did not become idle in 120 s: $(sinfo -N -l 2>&1)"
    sleep 0.5
done

# A two-point sweep of a tiny scene.
{ tiny_scene tiny 3; echo "checkpoint_interval = 2000"; } >"$work/tiny.toml"
cat >"$work/spec.toml" <<'EOF'
scene = "tiny.toml"
[grid]
plow.angle = [30, 60]
EOF

"$furrow" sweep "$work/spec.toml" -o "$work/slurm-out" --slurm --partition furrow --time 10:00 --cpus-per-task 1 \
    || fail "furrow sweep --slurm failed"
grep -q -- '--array=0-1' "$work/slurm-out/sweep.sbatch" || fail "sweep.sbatch has no --array=0-1: $(cat "$work/slurm-out/sweep.sbatch")"
job=$(sbatch --parsable "$work/slurm-out/sweep.sbatch") || fail "sbatch refused the job array"
job=${job%%;*}
echo "submitted job array $job"

# Wait until no task of the array is pending, configuring, running or completing.
deadline=$((SECONDS + 900))
while :; do
    states=$(squeue -h -j "$job" -t PD,CF,R,CG,S -o '%T %r' 2>&1) || fail "squeue failed: $states"
    [ -z "$states" ] && break
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null || fail "a daemon (pid $pid) died while the array ran"; done
    [ $SECONDS -lt $deadline ] || fail "the array did not finish in 900 s: $states"
    sleep 1
done
scontrol show job "$job" | grep -E 'JobState|ExitCode' | sort | uniq -c

"$furrow" sweep --collect "$work/slurm-out" || fail "furrow sweep --collect: exit $? ($(cat "$work"/slurm-out/status/*.failed 2>/dev/null))"
"$furrow" sweep "$work/spec.toml" -o "$work/local-out" -j 2 -q || fail "the local sweep failed"

hashes() { grep -o '"state_hash": "[0-9a-f]*"' "$1/sweep.json"; }
slurm_hashes=$(hashes "$work/slurm-out")
local_hashes=$(hashes "$work/local-out")
echo "slurm: $slurm_hashes"
echo "local: $local_hashes"
[ "$(wc -l <<<"$slurm_hashes")" = 2 ] || fail "the Slurm sweep has not two finished points: $(cat "$work/slurm-out/sweep.csv")"
[ "$slurm_hashes" = "$local_hashes" ] || fail "the Slurm and the local sweep differ"
grep -q ',done,' "$work/slurm-out/sweep.csv" || fail "no point done in sweep.csv"
echo "PASS: the Slurm job array and the local sweep end with the same state hashes"
cleanup
exit 0
