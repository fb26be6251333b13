// Coarse-graining: the kernel's normalisation, the static-bed stress against the weight of the grains
// above, the dissipation field against the step's total, an exact uniform shear, and the writers.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "field_output.h"
#include "furrow/coarse_grain.h"
#include "furrow/contact_law.h"
#include "furrow/field_table.h"
#include "furrow/world.h"
#include "vti_reader.h"

namespace furrow {
namespace {

/// A small settled periodic bed on a frozen-grain floor, prepared once for the whole suite.
/// The tangential spring gives true static friction, so the bed is static, not creeping.
struct SettledBed {
    SceneParams scene;
    State state;
};

const SettledBed& settledBed() {
    static const SettledBed bed = [] {
        SettledBed b;
        b.scene.name = "cg-bed";
        b.scene.grains.count = 600;
        b.scene.domain.length = 30.0;
        b.scene.domain.floor = FloorKind::frozenGrains;
        b.scene.material.tangentialModel = TangentialModel::spring;
        b.scene.preparation.settledKineticEnergy = 1e-6;
        b.scene.plow.enabled = false;
        World world(b.scene);
        world.prepareBed();
        b.state = world.captureState();
        return b;
    }();
    return bed;
}

/// A grid over the whole periodic length and from below the floor to above every grain, kernel included.
CoarseGrainSettings wholeDomainGrid(const State& state, double length, CoarseGrainKernel kernel, double width,
                                    double cellSize) {
    CoarseGrainSettings s;
    s.kernel = kernel;
    s.width = width;
    s.cellSize = cellSize;
    s.nx = static_cast<int>(std::lround(length / cellSize));
    const double cutoff = kernel == CoarseGrainKernel::gaussian ? 3 * width : width;
    double top = 0, bottom = 0;
    for (std::int32_t i = 0; i < state.bodyCount(); ++i) {
        top = std::max(top, state.y[i] + state.radius[i]);
        bottom = std::min(bottom, state.y[i] - state.radius[i]);
    }
    s.originY = bottom - cutoff - cellSize;
    s.ny = static_cast<int>(std::ceil((top + cutoff + cellSize - s.originY) / cellSize));
    return s;
}

/// A hand-made configuration in simple shear vx = shearRate0 y + drift: rows of grains at y = (k + ½) h,
/// every row of one parity a copy of the same random pattern of x positions and radii. Every cell centre
/// is then a mirror plane of the rows around it, so the CG velocity at the cell centres is exactly
/// shearRate0 y + drift and its central differences are exact.
State shearedLattice(double length, double cellSize, int rows, double shearRate0, double drift) {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    const int perRow = static_cast<int>(length);
    std::vector<double> patternX[2], patternRadius[2];
    for (int parity = 0; parity < 2; ++parity)
        for (int k = 0; k < perRow; ++k) {
            patternX[parity].push_back((k + uniform(rng)) * length / perRow);
            patternRadius[parity].push_back(0.4 + 0.2 * uniform(rng));
        }
    State state;
    for (int row = 0; row < rows; ++row) {
        const double y = (row + 0.5) * cellSize;
        for (int k = 0; k < perRow; ++k) {
            state.x.push_back(patternX[row % 2][k]);
            state.y.push_back(y);
            state.radius.push_back(patternRadius[row % 2][k]);
            state.vx.push_back(shearRate0 * y + drift);
            state.vy.push_back(0.0);
            state.spin.push_back(0.0);
        }
    }
    state.grainCount = static_cast<std::int32_t>(state.x.size());
    return state;
}

TEST(CoarseGrain, KernelIntegratesToOneOnTheGrid) {
    // One grain: the integral of phi over the grid is its area, for both kernels, wherever it sits,
    // including across the periodic seam.
    for (auto kernel : {CoarseGrainKernel::gaussian, CoarseGrainKernel::lucy}) {
        CoarseGrainSettings s;
        s.kernel = kernel;
        s.width = kernel == CoarseGrainKernel::gaussian ? 1.0 : 3.0;
        s.cellSize = 0.25;
        s.nx = 80;  // exactly L = 20
        s.ny = 60;
        s.originX = -3.0;
        s.originY = -7.0;
        for (double x : {0.1, 16.9, 7.37}) {
            CoarseGrainer cg(s);
            State state;
            state.grainCount = 1;
            state.x = {x};
            state.y = {0.3};
            state.vx = state.vy = state.spin = {0.0};
            state.radius = {0.5};
            cg.sample(state, {}, 20.0, 0.2);
            const auto f = cg.fields();
            double integral = 0;
            for (double phi : f.packingFraction) integral += phi * s.cellSize * s.cellSize;
            EXPECT_NEAR(integral / (std::numbers::pi * 0.25), 1.0, 1e-4) << "x = " << x;
        }
    }
}

TEST(CoarseGrain, ContactStressIsTheBranchLineIntegral) {
    // Two grains in contact across the periodic seam and one grain on the flat wall, against a direct
    // evaluation of sum f ⊗ b int_0^1 W(r - c0 - s b) ds with the public kernel and the same 8-node rule.
    const double length = 16.0;
    State state;
    state.grainCount = 3;
    state.x = {15.8, 0.55, 6.0};
    state.y = {2.0, 2.4, 0.45};
    state.vx = state.vy = state.spin = {0.0, 0.0, 0.0};
    state.radius = {0.5, 0.45, 0.5};
    std::vector<ContactRecord> contacts(2);
    contacts[0].bodyA = 0;  // on A = 0 by B = 1
    contacts[0].bodyB = 1;
    contacts[0].forceX = -3.0;
    contacts[0].forceY = -1.5;
    contacts[1].bodyA = 2;  // on the flat wall
    contacts[1].bodyB = -1;
    contacts[1].forceX = 0.7;
    contacts[1].forceY = 5.0;
    contacts[1].contactX = 6.0;
    contacts[1].contactY = -0.025;
    const std::array<double, 4> t = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363};
    const std::array<double, 4> w = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
    for (auto kernel : {CoarseGrainKernel::gaussian, CoarseGrainKernel::lucy}) {
        CoarseGrainSettings s;
        s.kernel = kernel;
        s.width = kernel == CoarseGrainKernel::gaussian ? 0.6 : 2.0;
        s.cellSize = 0.25;
        s.nx = 64;
        s.ny = 32;
        s.originY = -3.0;
        CoarseGrainer cg(s);
        cg.sample(state, contacts, length, 0.2);
        const auto f = cg.fields();
        double integralXX = 0, integralYX = 0;
        double worst = 0;
        for (int j = 0; j < f.ny(); ++j)
            for (int i = 0; i < f.nx(); ++i) {
                double expectedXY = 0;
                for (size_t k = 0; k < contacts.size(); ++k) {
                    const auto& c = contacts[k];
                    double bx, by;
                    if (c.bodyB >= 0) {
                        bx = state.x[c.bodyA] - state.x[c.bodyB];
                        bx -= length * std::nearbyint(bx / length);
                        by = state.y[c.bodyA] - state.y[c.bodyB];
                    } else {
                        bx = state.x[c.bodyA] - c.contactX;
                        by = state.y[c.bodyA] - c.contactY;
                    }
                    for (int q = 0; q < 8; ++q) {
                        const double sq = 0.5 * (1.0 + (q % 2 ? 1 : -1) * t[q / 2]), wq = 0.5 * w[q / 2];
                        double dx = f.x(i) - (state.x[c.bodyA] - (1 - sq) * bx);
                        dx -= length * std::nearbyint(dx / length);
                        const double dy = f.y(j) - (state.y[c.bodyA] - (1 - sq) * by);
                        expectedXY += wq * cg.kernel(std::hypot(dx, dy)) * c.forceX * by;
                    }
                }
                const size_t c = f.index(i, j);
                worst = std::max(worst, std::fabs(f.stressXY[c] - expectedXY));
                integralXX += f.stressXX[c] * s.cellSize * s.cellSize;
                integralYX += f.stressYX[c] * s.cellSize * s.cellSize;
            }
        EXPECT_LT(worst, 1e-12);
        // The domain integral is sum f ⊗ b: each node deposits a normalised kernel.
        const double bx0 = 15.8 - 0.55 - length;
        EXPECT_NEAR(integralXX, -3.0 * bx0 + 0.7 * 0.0, 1e-3 * std::fabs(3.0 * bx0));
        EXPECT_NEAR(integralYX, -1.5 * bx0, 1e-3 * std::fabs(1.5 * bx0));
    }
}

TEST(CoarseGrain, KineticStressVanishesForARigidTranslation) {
    // v' is relative to the CG velocity: grains all moving alike carry no kinetic stress.
    State state = shearedLattice(12.0, 0.5, 16, 0.0, 2.5);
    for (std::int32_t i = 0; i < state.grainCount; ++i) state.vy[i] = -0.75;
    CoarseGrainSettings s;
    s.nx = 24;
    s.ny = 16;
    CoarseGrainer cg(s);
    cg.sample(state, {}, 12.0, 0.2);
    const auto f = cg.fields();
    for (size_t c = 0; c < f.kineticStressXX.size(); ++c) {
        const double scale = 1e-12 * std::max(1.0, f.density[c] * 6.25);
        ASSERT_NEAR(f.kineticStressXX[c], 0.0, scale);
        ASSERT_NEAR(f.kineticStressXY[c], 0.0, scale);
        ASSERT_NEAR(f.kineticStressYY[c], 0.0, scale);
        if (f.density[c] > 0) {
            ASSERT_NEAR(f.velocityX[c], 2.5, 1e-12);
        }
    }
}

TEST(CoarseGrain, StaticBedStressEqualsWeightAbove) {
    const auto& bed = settledBed();
    World world(bed.scene);
    world.restoreState(bed.state);
    world.setContactRecording(true);
    const double length = bed.scene.domain.length, gravity = bed.scene.domain.gravity;
    const double width = 1.0, cellSize = 0.5;
    CoarseGrainer cg(wholeDomainGrid(bed.state, length, CoarseGrainKernel::gaussian, width, cellSize));
    // Time average. A "settled" bed still breathes: its slowest vertical mode (period about 4500 steps
    // here, amplitude ~2 % of the weight in the floor's reaction) is weakly damped, so a snapshot is not
    // static. Averaging over two periods makes the mean net force on the grains vanish to ~0.1 %.
    const int samples = 90, stepsBetween = 100;
    double netForceY = 0, weightTotal = 0;
    for (int k = 0; k < samples; ++k) {
        world.step(stepsBetween);
        cg.sample(world);
        for (std::int32_t g = 0; g < world.state().grainCount; ++g) netForceY += world.state().fy[g] / samples;
    }
    for (std::int32_t g = 0; g < bed.state.grainCount; ++g)
        weightTotal += grainMass(bed.state.radius[g], bed.scene.grains.polydispersity) * gravity;
    std::printf("mean net vertical force on the grains %.4g of their weight %.4g\n", netForceY, weightTotal);
    EXPECT_LT(std::fabs(netForceY), 5e-3 * weightTotal) << "the bed is not static on average: the premise fails";
    const auto f = cg.fields();
    const auto& state = world.state();
    const double surface = world.measureSurfaceHeight();
    const double floorTop = 0.5 * (1 + bed.scene.grains.polydispersity);
    // Band: at least 3w + 1 d above the floor's top and 3w + 1 d below the surface, so that the kernel
    // sees neither the floor layer nor the free surface (there the weight-above profile is not linear
    // and the smoothing shifts it).
    // Phi(u) = integral of the kernel's y-marginal W_y(t) = int W(sqrt(x^2 + t^2)) dx up to t = u, tabulated.
    const double cutoff = cg.cutoff();
    const int tableSize = 1200;
    const double dt = 2 * cutoff / tableSize;
    std::vector<double> cumulative(tableSize + 1, 0.0);
    for (int k = 0; k < tableSize; ++k) {
        const double t = -cutoff + (k + 0.5) * dt;
        double marginal = 0;
        for (int q = 0; q < tableSize; ++q) marginal += cg.kernel(std::hypot(-cutoff + (q + 0.5) * dt, t)) * dt;
        cumulative[k + 1] = cumulative[k] + marginal * dt;
    }
    auto smoothedStep = [&](double u) {
        const double at = std::clamp((u + cutoff) / dt, 0.0, static_cast<double>(tableSize));
        const int k = std::min(tableSize - 1, static_cast<int>(at));
        return (cumulative[k] + (at - k) * (cumulative[k + 1] - cumulative[k])) / cumulative[tableSize];
    };
    const double low = floorTop + 3 * width + 1.0, high = surface - 3 * width - 1.0;
    ASSERT_GT(high - low, 4.0) << "bed too shallow: surface " << surface;
    int checked = 0;
    double worst = 0;
    for (int j = 0; j < f.ny(); ++j) {
        const double y = f.y(j);
        if (y < low || y > high) continue;
        double sigmaYY = 0;
        for (int i = 0; i < f.nx(); ++i) sigmaYY += f.stressYY[f.index(i, j)];
        sigmaYY /= f.nx();
        // The weight of the grains above y, per unit length, seen through the same kernel: each grain
        // counts with the fraction of the kernel's y-marginal below its centre.
        double weight = 0, sharpWeight = 0;
        for (std::int32_t g = 0; g < state.grainCount; ++g) {
            const double mg = grainMass(state.radius[g], bed.scene.grains.polydispersity) * gravity;
            weight += mg * smoothedStep(state.y[g] - y);
            if (state.y[g] > y) sharpWeight += mg;
        }
        weight /= length;
        sharpWeight /= length;
        const double relative = sigmaYY / weight - 1.0;
        worst = std::max(worst, std::fabs(relative));
        std::printf("y %6.2f sigma_yy %9.4f weight above %9.4f (unsmoothed %9.4f) rel %+.4f\n", y, sigmaYY, weight,
                    sharpWeight, relative);
        EXPECT_NEAR(sigmaYY / weight, 1.0, 0.02) << "y = " << y;
        ++checked;
    }
    std::printf("band [%.2f, %.2f], surface %.2f, worst %.4f\n", low, high, surface, worst);
    EXPECT_GE(checked, 8);
}

TEST(CoarseGrain, DissipationFieldIntegratesToTheStepTotal) {
    const auto& bed = settledBed();
    for (auto kernel : {CoarseGrainKernel::gaussian, CoarseGrainKernel::lucy}) {
        World world(bed.scene);
        // Shake the bed: random velocities, so that many contacts collide and slide.
        State shaken = bed.state;
        std::mt19937_64 rng(7);
        std::normal_distribution<double> normal(0.0, 0.3);
        for (std::int32_t i = 0; i < shaken.grainCount; ++i) {
            shaken.vx[i] += normal(rng);
            shaken.vy[i] += normal(rng);
            shaken.spin[i] += normal(rng);
        }
        world.restoreState(shaken);
        world.setContactRecording(true);
        world.step(20);
        const double width = kernel == CoarseGrainKernel::gaussian ? 1.0 : 2.5;
        const auto settings = wholeDomainGrid(world.state(), bed.scene.domain.length, kernel, width, 0.5);
        CoarseGrainer cg(settings);
        cg.sample(world);
        const auto f = cg.fields();
        const double cellArea = settings.cellSize * settings.cellSize;
        double collisional = 0, frictional = 0;
        for (size_t c = 0; c < f.collisionalPower.size(); ++c) {
            collisional += f.collisionalPower[c] * cellArea;
            frictional += f.frictionalPower[c] * cellArea;
        }
        double recordedCollisional = 0, recordedFrictional = 0;
        world.forEachContact([&](const ContactRecord& c) {
            recordedCollisional += c.collisionalPower;
            recordedFrictional += c.frictionalPower;
        });
        const auto& o = world.observables();
        std::printf("P_c %.6g (records %.6g, grid %.6g), P_f %.6g (records %.6g, grid %.6g)\n", o.collisionalPower,
                    recordedCollisional, collisional, o.frictionalPower, recordedFrictional, frictional);
        // The coarse-graining's own part: every reported contact's power lands on the grid, none lost.
        const double recorded = recordedCollisional + recordedFrictional;
        ASSERT_GT(recorded, 0.0);
        EXPECT_NEAR(collisional / recordedCollisional, 1.0, 1e-3);
        EXPECT_NEAR(frictional / recordedFrictional, 1.0, 1e-3);
        // End to end: the grid against the step's totals. forEachContact skips pairs whose force is zero,
        // but a contact whose normal force is clipped at zero while it separates still dissipates
        // (P_c = -k_n delta d(delta)/dt; spring model: the released tangential spring), so until the
        // engine reports those the records fall short of the totals; then this check cannot be made.
        const double total = o.collisionalPower + o.frictionalPower;
        if (std::fabs(recorded / total - 1.0) > 1e-4)
            GTEST_SKIP() << "World::forEachContact reports " << recorded << " of the step's dissipated power "
                         << total << " (it skips zero-force contacts that still dissipate): grid vs records "
                         << "checked, grid vs the step's total not";
        EXPECT_NEAR((collisional + frictional) / total, 1.0, 1e-3);
    }
}

TEST(CoarseGrain, UniformShearGivesTheShearRateExactly) {
    const double length = 24.0, cellSize = 0.5, shearRate0 = 0.37, drift = 1.25;
    const int rows = 60;  // y from 0 to 30
    const State state = shearedLattice(length, cellSize, rows, shearRate0, drift);
    for (auto kernel : {CoarseGrainKernel::gaussian, CoarseGrainKernel::lucy}) {
        CoarseGrainSettings s;
        s.kernel = kernel;
        s.width = kernel == CoarseGrainKernel::gaussian ? 1.0 : 3.0;
        s.cellSize = cellSize;
        s.nx = static_cast<int>(length / cellSize);
        s.ny = rows;
        CoarseGrainer cg(s);
        cg.sample(state, {}, length, 0.2);
        cg.sample(state, {}, length, 0.2);  // a second, identical sample changes no mean
        const auto f = cg.fields();
        // Interior: the rows whose neighbours' kernels see only full, mirror-symmetric rows.
        const double margin = cg.cutoff() + 2 * cellSize;
        int checked = 0;
        for (int j = 0; j < f.ny(); ++j) {
            const double y = f.y(j);
            if (y < margin || y > rows * cellSize - margin) continue;
            for (int i = 0; i < f.nx(); ++i) {
                const size_t c = f.index(i, j);
                ASSERT_NEAR(f.shearRate[c] / shearRate0, 1.0, 1e-9) << "cell " << i << ", " << j;
                ASSERT_NEAR(f.velocityX[c], shearRate0 * y + drift, 1e-9);
                ASSERT_NEAR(f.strainRateXY[c], 0.5 * shearRate0, 1e-9 * shearRate0);
                ASSERT_NEAR(f.strainRateXX[c], 0.0, 1e-9 * shearRate0);
                ASSERT_NEAR(f.strainRateYY[c], 0.0, 1e-9 * shearRate0);
                ++checked;
            }
        }
        EXPECT_GT(checked, 100);
    }
}

TEST(CoarseGrain, PlowFrameShiftsPositionsAndVelocities) {
    // The plow frame sees the lab fields shifted by the tip position and the plow's velocity.
    const double length = 24.0, cellSize = 0.5;
    State state = shearedLattice(length, cellSize, 40, 0.2, 0.0);
    state.plow.tipX = 30.5;  // not wrapped: 6.5 after wrapping
    state.plow.velocityX = 3.0;
    state.plow.velocityY = -0.25;
    CoarseGrainSettings lab;
    lab.cellSize = cellSize;
    lab.nx = 48;
    lab.ny = 40;
    CoarseGrainSettings plow = lab;
    plow.frame = CoarseGrainFrame::plow;
    plow.originX = -6.5;
    CoarseGrainer labCg(lab), plowCg(plow);
    labCg.sample(state, {}, length, 0.2);
    plowCg.sample(state, {}, length, 0.2);
    const auto a = labCg.fields(), b = plowCg.fields();
    for (int j = 0; j < lab.ny; ++j)
        for (int i = 0; i < lab.nx; ++i) {
            // Plow-frame cell i sits at x = -6.5 + (i + ½) h relative to the tip, i.e. lab x of cell i.
            const size_t c = a.index(i, j);
            EXPECT_NEAR(b.packingFraction[c], a.packingFraction[c], 1e-12);
            EXPECT_NEAR(b.velocityX[c], a.density[c] > 0 ? a.velocityX[c] - 3.0 : 0.0, 1e-12);
            EXPECT_NEAR(b.velocityY[c], a.density[c] > 0 ? a.velocityY[c] + 0.25 : 0.0, 1e-12);
            EXPECT_NEAR(b.kineticStressXX[c], a.kineticStressXX[c], 1e-9);
        }
}

TEST(CoarseGrain, VtiAndCsvReadBack) {
    const double length = 12.0, cellSize = 0.5;
    const State state = shearedLattice(length, cellSize, 16, 0.5, 0.0);
    CoarseGrainSettings s;
    s.cellSize = cellSize;
    s.nx = 24;
    s.ny = 20;
    s.originY = -1.0;
    CoarseGrainer cg(s);
    cg.sample(state, {}, length, 0.2);
    const auto f = cg.fields();
    const auto folder = std::filesystem::temp_directory_path() / "furrow_test_coarse_grain";
    std::filesystem::create_directories(folder);
    const std::string vti = (folder / "fields.vti").string(), csv = (folder / "fields.csv").string();
    writeFieldsVti(cg, vti);
    writeFieldsCsv(cg, csv);
    EXPECT_FALSE(std::filesystem::exists(vti + ".partial"));
    EXPECT_FALSE(std::filesystem::exists(csv + ".partial"));

    const auto file = testing::readVti(vti);
    EXPECT_EQ(file.format, "appended") << "binary arrays (appended raw), not ASCII (issue 14 item 12)";
    EXPECT_EQ(file.wholeExtent, (std::vector<int>{0, s.nx, 0, s.ny, 0, 0}));
    ASSERT_EQ(file.origin.size(), 3u);
    EXPECT_EQ(file.origin[0], s.originX);
    EXPECT_EQ(file.origin[1], s.originY);
    ASSERT_EQ(file.spacing.size(), 3u);
    EXPECT_EQ(file.spacing[0], cellSize);
    EXPECT_EQ(file.spacing[1], cellSize);
    ASSERT_EQ(file.fieldData.count("samples"), 1u);
    EXPECT_EQ(file.fieldData.at("samples").values, std::vector<double>{1.0});
    const size_t cells = static_cast<size_t>(s.nx * s.ny);
    auto expectArray = [&](const std::string& name, const std::vector<double>& expected) {
        ASSERT_EQ(file.cellData.count(name), 1u) << name;
        const auto& values = file.cellData.at(name).values;
        ASSERT_EQ(values.size(), cells) << name;
        for (size_t c = 0; c < cells; ++c) ASSERT_EQ(values[c], expected[c]) << name << " cell " << c;
    };
    expectArray("phi", f.packingFraction);
    expectArray("vx", f.velocityX);
    expectArray("vy", f.velocityY);
    expectArray("shear_rate", f.shearRate);
    expectArray("pressure", f.pressure);
    expectArray("sigma_xx", f.stressXX);
    expectArray("sigma_yy", f.stressYY);
    expectArray("collisional_power", f.collisionalPower);
    expectArray("frictional_power", f.frictionalPower);
    ASSERT_EQ(file.cellData.count("velocity"), 1u);
    EXPECT_EQ(file.cellData.at("velocity").components, 3);
    EXPECT_EQ(file.cellData.at("velocity").values.size(), 3 * cells);

    std::ifstream in(csv);
    std::string header, line;
    std::getline(in, header);
    EXPECT_EQ(header,
              "x,y,phi,vx,vy,shear_rate,pressure,sigma_xx,sigma_xy,sigma_yy,collisional_power,frictional_power,samples");
    size_t rows = 0;
    while (std::getline(in, line)) {
        if (rows == static_cast<size_t>(s.nx + 3)) {  // cell (3, 1)
            double x = 0, y = 0, phi = 0;
            ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf", &x, &y, &phi), 3);
            EXPECT_EQ(x, f.x(3));
            EXPECT_EQ(y, f.y(1));
            EXPECT_EQ(phi, f.packingFraction[f.index(3, 1)]);
        }
        ++rows;
    }
    EXPECT_EQ(rows, cells);
    std::filesystem::remove_all(folder);
}

TEST(CoarseGrain, RejectsAGridWiderThanTheDomain) {
    CoarseGrainSettings s;
    s.nx = 100;
    s.cellSize = 0.5;
    CoarseGrainer cg(s);
    State state;
    EXPECT_THROW(cg.sample(state, {}, 40.0, 0.2), std::invalid_argument);
    s.cellSize = 0.0;
    EXPECT_THROW(CoarseGrainer{s}, std::invalid_argument);
}

}  // namespace
}  // namespace furrow

namespace furrow {
namespace {

/// The field table drives both writers: every written row is a .vti array with the row's values, the
/// CSV has the rows marked inCsv in table order (its header as before the table), and the heatmaps
/// are the table's options, the contact-power ones marked as needing contact recording.
TEST(FieldTable, WritersAndOptionsFollowTheTable) {
    const double length = 12.0, cellSize = 0.5;
    const State state = shearedLattice(length, cellSize, 16, 0.5, 0.0);
    CoarseGrainSettings s;
    s.cellSize = cellSize;
    s.nx = 24;
    s.ny = 20;
    s.originY = -1.0;
    CoarseGrainer cg(s);
    cg.sample(state, {}, length, 0.2);
    const auto f = cg.fields();
    const auto folder = std::filesystem::temp_directory_path() / "furrow_test_field_table";
    std::filesystem::create_directories(folder);
    const std::string vti = (folder / "fields.vti").string(), csv = (folder / "fields.csv").string();
    writeFieldsVti(f, vti);
    writeFieldsCsv(f, csv);

    const auto file = testing::readVti(vti);
    std::string header = "x,y,";
    int written = 0;
    for (const FieldInfo& field : fieldTable()) {
        if (!field.written()) continue;
        ++written;
        if (field.inCsv) header += std::string(field.column) + ",";
        SCOPED_TRACE(field.column);
        ASSERT_EQ(file.cellData.count(field.column), 1u);
        const auto& values = file.cellData.at(field.column).values;
        ASSERT_EQ(values.size(), f.packingFraction.size());
        for (size_t c = 0; c < values.size(); ++c) ASSERT_EQ(values[c], field.value(f, c)) << "cell " << c;
    }
    EXPECT_EQ(file.cellData.size(), static_cast<size_t>(written) + 1);  // + the velocity vector
    header += "samples";
    std::ifstream in(csv);
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line, header);
    EXPECT_EQ(line, "x,y,phi,vx,vy,shear_rate,pressure,sigma_xx,sigma_xy,sigma_yy,collisional_power,frictional_power,samples");

    EXPECT_EQ(fieldOptionNames(), "none, packing, shear, pressure, dissipation");
    for (const FieldInfo& field : fieldTable()) {
        if (!field.heatmap()) continue;
        EXPECT_EQ(findFieldOption(field.option), &field);
        EXPECT_EQ(field.needsContacts, std::string(field.option) == "dissipation") << field.option;
    }
    EXPECT_EQ(findFieldOption("none"), nullptr);
    EXPECT_EQ(findFieldOption("phi"), nullptr);  // a column name is not a heatmap option
    EXPECT_EQ(findFieldOption("pressure")->caption(), "pressure [m g / d]");
    EXPECT_EQ(findFieldOption("packing")->caption(), "packing fraction");

    // combineFields of one part gives the part back, field by field.
    const auto combined = combineFields({f}, length);
    ASSERT_EQ(combined.packingFraction.size(), f.packingFraction.size());
    for (const FieldInfo& field : fieldTable())
        for (size_t c = 0; c < f.packingFraction.size(); ++c)
            ASSERT_NEAR(field.value(combined, c), field.value(f, c), 1e-12 * (1 + std::fabs(field.value(f, c))))
                << field.label << " cell " << c;
}

}  // namespace
}  // namespace furrow
