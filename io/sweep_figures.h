// furrow — the figures of a sweep (OUT/figures/*.png, each with the same data as CSV beside it), drawn
// headless by the figure library the app's plots use (plot/), from the sweep table's numbers, with the
// fits of the analysis library (furrow/analysis/fit.h, friction.h). Which figures a sweep gets depends on
// what it varies (the paper's numbering):
//   fig5_drag_vs_speed, fig5_mass_vs_speed   plow.speed swept: F_D and M against v (a series per tip depth)
//   fig6_lift_vs_mass, fig6_drag_vs_mass     plow.speed swept: F_L, F_D against M, a series and a line per v
//   fig7_lift_vs_mass, fig7_drag_vs_mass     plow.angle swept: the same per angle of attack
//   fig9_frictional_fraction                 material.friction swept: P_f / P_d against mu, a series per e
//   fig10_drag_vs_load                       two or more points: F_D against F_L + M g, mu_eff through the
//                                            origin, and the per-point ratios' mean, scatter and range
//   washboard_growth_vs_speed                plow.speed swept with a free blade: the ripples' growth rate per lap
//                                            (summary.json's ripples) against v, a series per plow.blade_mass
//   oscillation_lift_gain, _phase            plow.frequency swept with an oscillating plow: the lift's Fourier
//                                            response |F_L| / |y| and its phase against f, a series per amplitude
//   fig4_spectra                             the first finished point's lift and drag spectra (log-log)
//   rheology_mu_vs_inertial_number           points with fields: local mu against I over the flowing cells,
//                                            with mu = mu_s + b I (io/rheology.h)
// M is the area estimate (plowed_mass_area) throughout; error bars are the steady means' block errors.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "sweep.h"

namespace furrow {

/// One point of the sweep table as the figures read it.
struct SweepTableRow {
    std::string point;                     ///< the point's folder name under points/
    std::vector<std::string> values;       ///< per swept key (plan.keys), as in the table
    bool done = false;                     ///< summary.json exists
    std::map<std::string, double> numbers; ///< the table's numeric columns (lift_force, lift_force_error, ...)
    double gravity = 1;                    ///< the point's domain.gravity (from summary.json's scene)
    double polydispersity = 0.2;           ///< the point's grains.polydispersity (for the grain density rho_p)
};

/// Writes OUT/figures/NAME.png and NAME.csv for the figures the finished points allow; returns the
/// names written. Throws CommandError (exit 3) if a file cannot be written.
std::vector<std::string> writeSweepFigures(const SweepPlan& plan, const std::vector<SweepTableRow>& rows, const std::string& outDir);

}  // namespace furrow
