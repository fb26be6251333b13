# furrow tests — sourced by the shell tests (paraview_readers.sh, slurm_sweep.sh): the tiny plow scene
# they run (100 grains, L = 12 d, one thread, a 3 d blade 1 d deep).
#
# tiny_scene NAME TOTAL_TIME: prints the scene up to and inside its [run] table (total_time and
# sample_interval), so the caller may append more [run] keys and then further tables.
tiny_scene() {
    cat <<TOML
name = "$1"
[grains]
count = 100
[domain]
length = 12.0
[numerics]
threads = 1
max_overlap_fraction = 1.0
[preparation]
settled_kinetic_energy = 1e-2
max_settle_time = 60.0
[plow]
length = 3.0
tip_depth = 1.0
lowering_speed = 1.0
start_clearance = 0.5
[run]
total_time = $2
sample_interval = 10
TOML
}
