// furrow — `furrow accuracy`: speed against accuracy of the numerical settings (issue 10).
//
// Reference problems, each run over a grid of settings ([numerics] integrator, dt_over_tau, skin,
// precision, [material] tangential_model; precision = float with velocity Verlet only), every run timed
// in the same invocation:
//   two_disk_collision  head-on pairs across the size range (smallest, mean, largest, smallest with
//                       largest) against the analytic clipped spring-dashpot: restitution, contact time
//   sliding_disk        a disk thrown without spin on the flat wall: final speed against 2/3 v0 and the
//                       frictional dissipation against m v0^2 / 6 (disk, I = m r^2 / 2)
//   elastic_gas         frictionless, elastic disks bouncing on the flat wall under gravity: the largest
//                       drift of the total energy over the run, over the initial kinetic energy
//   resting_column      three grains at rest on the flat wall at x = 499.5 of a 500 d period: the
//                       grain-grain overlaps (~1e-4 d) against their static n m g / k_n (float's weak spot)
//   plow                the plow scene from one saved mound state: mean drag, lift and plowed mass over
//                       a fixed window against a reference run (velocity Verlet, dt = tau/400, same state
//                       and tangential model), with the window's block-averaged statistical error
// Writes
//   OUT/pareto.csv      one row per (problem, metric, setting): method, precision, dt_over_tau,
//                       tangential_model, skin, problem, error_metric, error, noise,
//                       wall_seconds_per_time_unit, particle_steps_per_second
//   OUT/pareto.png      the plow's drag: cost against error (log-log), a series per method and
//                       precision, the Pareto front, the default setting highlighted
//   OUT/pareto_PROBLEM_METRIC.png   the same for every other (problem, metric)
//   OUT/summary.txt     per (problem, metric): the default's error and cost, the cheapest setting within
//                       1 % and within 5 % and its speed-up over the default (also printed)
//   OUT/mound.state     the plow problem's starting state
// `--stability` instead bisects the critical dt/tau of each integrator, with the pair kernel in double and
// in float, for the stiffest pair kinds and the plow at v = 2, 4, 8, 16 and writes OUT/stability.csv
// (method, precision, case, measured_critical_dt_over_tau, analytic_critical_dt_over_tau), OUT/stability.png
// and the summary.
#pragma once

#include <csignal>
#include <string>

#include "furrow/params.h"

namespace furrow {

/// The three-disk pyramid of assets/scenes/pyramid.toml (embedded) with the given tangential model:
/// regularized Coulomb is pyramid.toml, the spring pyramid_spring.toml. The creep figure of `--stability`
/// and the wall-friction test run it.
SceneParams pyramidScene(TangentialModel model);

struct AccuracyOptions {
    std::string outDir;
    bool quick = false;      ///< the subset of about 2 minutes (a small plow bed, fewer settings)
    bool stability = false;  ///< the stability map instead of the chart
    bool force = false;      ///< reuse an existing output folder
    bool quiet = false;      ///< no progress line
    /// Testing: every run length (and the plow's bed) scaled by this (1: as stated; the test uses 0.1).
    double scale = 1.0;
    const volatile std::sig_atomic_t* stopRequested = nullptr;
};

/// Runs `furrow accuracy`; returns the exit code. Throws CommandError for bad options or output folders.
int runAccuracy(const AccuracyOptions& options);

}  // namespace furrow
