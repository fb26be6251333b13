// furrow — writes a furrow state (a settled or plowed paper bed) as a LAMMPS data file, plus a LAMMPS
// include file with the gran/hooke constants that match furrow's contact law for two mean disks.
//
//   export_lammps STATE_FILE DATA_FILE PARAMS_FILE
//
// Used by bench/compare_lammps.sh with bench/lammps/in.plow_bed, so that LAMMPS and furrow start from
// the very same configuration (positions, velocities, spins, radii, masses, floor, blade).
//
// Atom types: 1 dynamic grains, 2 frozen floor grains, 3 blade disks (moved by fix move).
// Masses: atom_style sphere reads a density and sets m = density * 4/3 pi r^3 even in 2D, so each grain
// gets density = m_furrow / (4/3 pi r^3) and LAMMPS ends up with furrow's mass (∝ area, mean 1).
// Floor and blade atoms are never integrated; they get mass 1e9 so that LAMMPS's m_eff of a
// grain–wall contact is the grain's mass (as with an immovable wall).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>

#include "bed_file.h"
#include "furrow/contact_law.h"
#include "furrow/world.h"
#include "paper_scene.h"

namespace {

constexpr double kFrozenMass = 1e9;  // floor and blade atoms (unit: m̄)

double sphereVolume(double r) { return 4.0 / 3.0 * std::numbers::pi * r * r * r; }

}  // namespace

int main(int argc, char** argv) {
    if (argc != 4) {
        std::fprintf(stderr, "usage: export_lammps STATE_FILE DATA_FILE PARAMS_FILE\n");
        return 2;
    }
    try {
        const furrow::SceneParams scene = furrow::bench::paperScene();
        const furrow::Model model = furrow::makeModel(scene);
        const furrow::State state = furrow::loadState(argv[1]);
        const double length = scene.domain.length;
        const double p = scene.grains.polydispersity;
        const int bodies = state.bodyCount();

        double ylo = 1e300, yhi = -1e300, grainMass = 0;
        for (int b = 0; b < bodies; ++b) {
            ylo = std::min(ylo, state.y[b] - state.radius[b]);
            yhi = std::max(yhi, state.y[b] + state.radius[b]);
        }
        ylo -= 1.0;
        yhi += 10.0;  // boundary "fm": LAMMPS grows the box if a grain flies higher

        std::FILE* data = std::fopen(argv[2], "w");
        if (!data) throw std::runtime_error(std::string("cannot write ") + argv[2]);
        std::fprintf(data, "LAMMPS data file from furrow state %s (step %lld, t = %.6f)\n\n", argv[1],
                     static_cast<long long>(state.step), state.time);
        std::fprintf(data, "%d atoms\n3 atom types\n\n", bodies);
        std::fprintf(data, "0 %.17g xlo xhi\n%.17g %.17g ylo yhi\n-0.5 0.5 zlo zhi\n\n", length, ylo, yhi);
        std::fprintf(data, "Atoms # sphere\n\n");
        for (int b = 0; b < bodies; ++b) {
            const int type = b < state.grainCount ? 1 : b < state.firstPlowDisk() ? 2 : 3;
            const double r = state.radius[b];
            const double mass = type == 1 ? furrow::grainMass(r, p) : kFrozenMass;
            if (type == 1) grainMass += mass;
            double x = state.x[b] - length * std::floor(state.x[b] / length);
            if (x >= length) x -= length;
            std::fprintf(data, "%d %d %.17g %.17g %.17g %.17g 0\n", b + 1, type, 2 * r, mass / sphereVolume(r), x,
                         state.y[b]);
        }
        std::fprintf(data, "\nVelocities\n\n");
        for (int b = 0; b < bodies; ++b)
            std::fprintf(data, "%d %.17g %.17g 0 0 0 %.17g\n", b + 1, state.vx[b], state.vy[b], state.spin[b]);
        std::fclose(data);

        // gran/hooke: F_n = kn delta - m_eff gamma_n v_n (not clipped), |F_t| = min(xmu |F_n|, m_eff gamma_t |v_t|).
        // Matched to furrow for two mean disks (k_n = k, m_eff = 1/2): same spring, same collision time,
        // e = 0.8 (LAMMPS does not clip, so zeta comes from the unclipped formula), same gamma_t.
        const double kn = furrow::normalStiffness(scene.material.stiffness, furrow::kMeanRadius / 2.0);
        const double e = scene.material.restitution.value_or(0.8);
        const double logE = std::log(e);
        const double zeta = -logE / std::sqrt(std::numbers::pi * std::numbers::pi + logE * logE);
        const double meanMeff = 0.5;
        const double cn = 2.0 * zeta * std::sqrt(kn * meanMeff);
        const double gammaN = cn / meanMeff;
        const double gammaT = scene.material.tangentialDamping / meanMeff;

        std::FILE* params = std::fopen(argv[3], "w");
        if (!params) throw std::runtime_error(std::string("cannot write ") + argv[3]);
        std::fprintf(params,
                     "# LAMMPS constants matching furrow's paper scene for two mean disks (from export_lammps)\n"
                     "# furrow: k = %g, eta = %.6g (e = %g with clipping), gamma_t = %g, mu = %g, dt = %.9g\n"
                     "variable kn equal %.17g\n"
                     "variable gamman equal %.17g\n"
                     "variable gammat equal %.17g\n"
                     "variable xmu equal %.17g\n"
                     "variable dt equal %.17g\n"
                     "variable skin equal %.17g\n"
                     "variable vplow equal %.17g\n",
                     scene.material.stiffness, model.eta, e, scene.material.tangentialDamping,
                     scene.material.friction, model.timeStep, kn, gammaN, gammaT, scene.material.friction,
                     model.timeStep, scene.numerics.skin, scene.plow.speed);
        std::fclose(params);

        std::printf("export_lammps: %d grains (mass %.6g), %d floor, %d blade disks, step %lld, tip (%.3f, %.3f)\n",
                    state.grainCount, grainMass, state.floorCount, state.plowDiskCount,
                    static_cast<long long>(state.step), state.plow.tipX, state.plow.tipY);
        std::printf("  furrow: k = %g eta = %.5g dt = %.6g;  LAMMPS: kn = %g gamma_n = %.5g gamma_t = %.5g\n",
                    scene.material.stiffness, model.eta, model.timeStep, kn, gammaN, gammaT);
    } catch (const std::exception& error) {
        std::fprintf(stderr, "export_lammps: %s\n", error.what());
        return 1;
    }
    return 0;
}
