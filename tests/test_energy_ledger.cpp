// furrow tests — the energy ledger: injected work = energy change + collisional + frictional loss.
#include <gtest/gtest.h>

#include <string>
#include <tuple>

#include "test_support.h"

namespace furrow {
namespace {

// A short plowing run on a small prepared bed: W_i = (E - E0) + D_c + D_f within 0.5 % of W_i.
TEST(EnergyLedger, PlowingRunCloses) {
    SceneParams scene = testing::smallPlowScene(400, 25.0, 6.0, 1.5);
    scene.plow.loweringSpeed = 2.0;   // reach the target depth in ~0.85 time units (3800 steps)
    scene.plow.startClearance = 0.2;
    World world(scene);
    world.prepareBed();
    world.placePlow();
    world.step(8000);
    const Observables& o = world.observables();
    const State& s = world.state();
    // The plow is down and working: holding at its depth and pushing a mound. W_i > 400 m̄ g d is more
    // than lifting the whole bed (400 grains) by one diameter (here W_i ~ 1300).
    EXPECT_EQ(s.plow.phase, PlowPhase::holding);
    EXPECT_GT(o.injectedWork, 400.0);
    EXPECT_GT(o.collisionalDissipation, 0.0);
    EXPECT_GT(o.frictionalDissipation, 0.0);
    const double balance = (o.totalEnergy() - s.ledger.initialEnergy) + o.collisionalDissipation +
                           o.frictionalDissipation;
    EXPECT_NEAR(balance - o.injectedWork, o.energyResidual, 1e-9 * o.injectedWork);
    EXPECT_LT(std::fabs(o.energyResidual), 0.005 * o.injectedWork)
        << "residual " << o.energyResidual << " of injected work " << o.injectedWork;
}

// resetLedger() right after restoreState() must start the ledger at the restored state's energy.
// (Until 393df19 restoreState zeroed the per-chunk sums without measuring the state, so initialEnergy
// became 0 and the residual was the whole energy of the bed.)
TEST(EnergyLedger, ResetLedgerAfterRestore) {
    SceneParams scene;
    scene.grains.count = 150;
    scene.domain.length = 15.0;
    scene.plow.enabled = false;
    World world(scene);
    world.prepareBed();
    const State state = world.captureState();
    const double energy = world.observables().totalEnergy();
    World restored(scene);
    restored.restoreState(state);
    restored.resetLedger();
    EXPECT_NEAR(restored.state().ledger.initialEnergy, energy, 1e-9 * std::fabs(energy));
    restored.step(10);
    EXPECT_LT(std::fabs(restored.observables().energyResidual), 1e-3 * std::fabs(energy));
}

// The ledger must close as well as velocity Verlet conserves energy: O(dt^2), bounded. The exact work
// of the two half kicks at step n is F(n) . v(n) dt with the FULL-step velocity v(n). Booking the
// dissipated powers with the half-step velocity v(n - 1/2) instead (the engine before 393df19) leaves a
// systematic error of F_d . F dt^2 / (2 m) per step: first order in dt, about zeta omega dt of the
// dissipated energy (0.84 % for this e = 0.5 collision at dt = tau / 100, halving with dt). With
// full-step booking the residual is ~3e-5 of the dissipated energy. Tolerance: 1e-3 of it.
TEST(EnergyLedger, DampedCollisionClosesToSecondOrder) {
    SceneParams scene = testing::twoDiskScene();
    scene.material.restitution = 0.5;
    scene.grains.explicitGrains = {ExplicitGrain{9.45, 5.0, 0.5, 1.0, 0.0, 0.0},
                                   ExplicitGrain{10.55, 5.0, 0.5, -1.0, 0.0, 0.0}};
    World world(scene);
    world.prepareBed();
    const auto measured = testing::measureCollision(world);
    const Observables& o = world.observables();
    ASSERT_GT(o.collisionalDissipation, 0.5);
    EXPECT_LT(std::fabs(o.energyResidual), 1e-3 * o.collisionalDissipation)
        << "residual " << o.energyResidual << " of dissipated " << o.collisionalDissipation
        << " (e = " << measured.restitution << ")";
}

// Issue 14 item 13: recording the contacts (a coarse-grained field sample) must not change what a
// step reports. Two runs from one bed, one recording on some steps: every step's powers (and the
// rest of the observables) must be the same bits. Before the fix the recording path summed P_c and
// P_f one pair at a time while the plain path summed four lanes at a time, so the sums differed in
// the last bits on the recorded rows. Both tangential models, on a bed with a flat wall (so the
// wall's powers are covered too).
// The step books P_c and P_f per body (the gather's per-grain terms, then the blade's and floor's side);
// a recording adds each pair's powers by the pairwise formula: the two are the same sums regrouped, so
// they agree to rounding, in either precision (float only rounds the stored pair results both read).
class RecordingDoesNotChangePowers : public ::testing::TestWithParam<std::tuple<TangentialModel, Precision>> {};

TEST_P(RecordingDoesNotChangePowers, EveryStepTheSameBits) {
    SceneParams scene = testing::smallPlowScene(300, 20.0, 5.0, 1.0);
    scene.material.tangentialModel = std::get<0>(GetParam());
    scene.numerics.precision = std::get<1>(GetParam());
    scene.domain.floor = FloorKind::flatWall;
    scene.plow.loweringSpeed = 3.0;
    scene.plow.startClearance = 0.2;
    World preparer(scene);
    preparer.prepareBed();
    preparer.placePlow();
    preparer.step(800);  // the blade is in the bed
    const State start = preparer.captureState();
    World plain(scene), sampled(scene);
    plain.restoreState(start);
    sampled.restoreState(start);
    int recordedSteps = 0, differingSteps = 0;
    for (int step = 0; step < 300; ++step) {
        const bool record = step % 7 == 3;
        sampled.setContactRecording(record);
        plain.step();
        sampled.step();
        recordedSteps += record;
        const Observables& a = plain.observables();
        const Observables& b = sampled.observables();
        if (a.collisionalPower != b.collisionalPower || a.frictionalPower != b.frictionalPower ||
            a.injectedPower != b.injectedPower || a.elastic != b.elastic)
            ++differingSteps;
        if (record) {
            // The recorded contacts add up to the step's totals (to rounding): they are the same powers.
            double collisional = 0, frictional = 0;
            sampled.forEachContact([&](const ContactRecord& c) {
                collisional += c.collisionalPower;
                frictional += c.frictionalPower;
            });
            EXPECT_NEAR(collisional, b.collisionalPower, 1e-9 * (std::fabs(b.collisionalPower) + 1));
            EXPECT_NEAR(frictional, b.frictionalPower, 1e-9 * (std::fabs(b.frictionalPower) + 1));
        }
    }
    EXPECT_GT(plain.observables().injectedWork, 0.0) << "the blade never touched the bed";
    EXPECT_EQ(differingSteps, 0) << "of " << recordedSteps << " recorded steps";
    EXPECT_EQ(stateHash(plain.state()), stateHash(sampled.state()));
}

INSTANTIATE_TEST_SUITE_P(Models, RecordingDoesNotChangePowers,
                         ::testing::Combine(::testing::Values(TangentialModel::regularizedCoulomb, TangentialModel::spring),
                                            ::testing::Values(Precision::doublePrecision, Precision::singlePrecision)),
                         [](const auto& param) {
                             return std::string(std::get<0>(param.param) == TangentialModel::spring ? "Spring"
                                                                                                   : "RegularizedCoulomb") +
                                    (std::get<1>(param.param) == Precision::singlePrecision ? "Float" : "Double");
                         });

}  // namespace
}  // namespace furrow
