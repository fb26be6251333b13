// furrow tests — the contact law (engine/src/pair_law.h): analytic constants, and the scalar and the
// wide (AVX2) instantiations of the one source giving the same bits.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "furrow/contact_law.h"
#include "pair_law.h"

namespace furrow {
namespace {

TEST(ContactLaw, EtaForRestitution) {
    const double eta = etaForRestitution(1e4, 0.8);
    EXPECT_NEAR(analyzeCollision(1e4, eta, 0.5).restitution, 0.8, 1e-9);
}

// The law's pair constants are MODEL.md's: k_n = 2 k r / R, c_n = eta R / (2 r) (to rounding).
TEST(ContactLaw, PairConstantsAreTheModelsOnes) {
    for (double r : {0.2, 0.25, 0.3, 0.5, 0.6}) {
        EXPECT_NEAR(normalStiffness(1e4, r), 2 * 1e4 * r / 0.5, 1e-12 * 1e4);
        EXPECT_NEAR(normalDamping(10.0, r), 10.0 * 0.5 / (2 * r), 1e-12 * 10.0);
    }
}

/// One random contact: a grain pair (or a wall, 1/r_j = 0) with velocities that make every branch
/// of the law likely: approaching and separating (F_n clipped at 0), sticking and sliding.
struct RandomContact {
    bool inContact;
    double normalX, normalY, overlap, curvature, relativeVx, relativeVy, rollingSpeed, stretch;
    double dampingSlip;  ///< the slip the spring's damper sees: v_s a little ahead of the half step's
};

RandomContact randomContact(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> unit(0.0, 1.0), centred(-1.0, 1.0);
    RandomContact c;
    c.inContact = unit(rng) < 0.85;
    const double angle = 2 * 3.141592653589793 * unit(rng);
    c.normalX = std::cos(angle);
    c.normalY = std::sin(angle);
    const double ri = 0.4 + 0.2 * unit(rng);
    const double rj = unit(rng) < 0.2 ? 0.0 : (unit(rng) < 0.2 ? 0.05 : 0.4 + 0.2 * unit(rng));  // wall, plow, grain
    c.curvature = 1 / ri + (rj > 0 ? 1 / rj : 0.0);
    c.overlap = c.inContact ? 0.02 * unit(rng) * unit(rng) : 0.0;
    // Speeds across decades: slow slips stick (|gamma v_s| < mu F_n), fast ones slide; a fast
    // separation clips F_n to zero.
    const double scale = std::pow(10.0, -4 + 5 * unit(rng));
    c.relativeVx = scale * centred(rng);
    c.relativeVy = scale * centred(rng);
    c.rollingSpeed = scale * centred(rng);
    c.stretch = unit(rng) < 0.3 ? 0.0 : 1e-3 * centred(rng);
    const double slip = (c.relativeVy * c.normalX - c.relativeVx * c.normalY) - c.rollingSpeed;
    c.dampingSlip = slip * (1 + 0.1 * centred(rng));
    return c;
}

std::uint64_t bitsOf(double value) {
    std::uint64_t bits;
    std::memcpy(&bits, &value, sizeof bits);
    return bits;
}

MaterialParams testMaterial(TangentialModel model) {
    MaterialParams material;
    material.stiffness = 1e4;
    material.friction = 0.3;
    material.tangentialDamping = 100;
    material.tangentialModel = model;
    material.tangentialStiffnessRatio = 0.5;
    return material;
}

/// Evaluates the law on contacts [0, n) one lane at a time (Scalar) and Wide's lanes at a time; every
/// output must agree bit for bit. Counts the branches taken so the test cannot pass on one branch.
/// Scalar = double with Wide = WideDouble; Scalar = float with Wide = WideFloat (the inputs rounded to
/// float in both as the kernel rounds them, the outputs widened to double exactly).
template <bool Spring, class Scalar = double, class Wide = WideDouble>
void expectScalarEqualsWide(bool advance) {
    const MaterialParams material = testMaterial(Spring ? TangentialModel::spring : TangentialModel::regularizedCoulomb);
    const double eta = 10.02, dt = 2.2e-4;
    const auto scalarLaw = contactLawConstants<Scalar>(material, eta, dt, advance);
    const auto wideLaw = contactLawConstants<Wide>(material, eta, dt, advance);
    constexpr int lanes = WideOps<Wide>::lanes;
    const int n = 40000;
    std::mt19937_64 rng(Spring ? 11 : 7);
    std::vector<RandomContact> contacts(n);
    for (auto& c : contacts) c = randomContact(rng);

    int clipped = 0, sliding = 0, sticking = 0, released = 0, firstTouches = 0;
    for (int first = 0; first + lanes <= n; first += lanes) {
        // The wide input, lane by lane from the same contacts.
        alignas(32) double nx[lanes], ny[lanes], overlap[lanes], curvature[lanes], vx[lanes], vy[lanes], roll[lanes],
            stretch[lanes], touching[lanes], dampingSlip[lanes];
        for (int l = 0; l < lanes; ++l) {
            const RandomContact& c = contacts[first + l];
            nx[l] = c.normalX, ny[l] = c.normalY, overlap[l] = c.overlap, curvature[l] = c.curvature;
            vx[l] = c.relativeVx, vy[l] = c.relativeVy, roll[l] = c.rollingSpeed, stretch[l] = c.stretch;
            dampingSlip[l] = c.dampingSlip;
            touching[l] = c.inContact ? 1.0 : 0.0;
        }
        using Ops = WideOps<Wide>;
        ContactKinematics<Wide> wide;
        wide.inContact = Ops::load(touching) > Ops::splat(0.5);
        wide.normalX = Ops::load(nx), wide.normalY = Ops::load(ny), wide.overlap = Ops::load(overlap);
        wide.curvature = Ops::load(curvature), wide.relativeVx = Ops::load(vx), wide.relativeVy = Ops::load(vy);
        wide.rollingSpeed = Ops::load(roll), wide.stretch = Ops::load(stretch), wide.dampingSlip = Ops::load(dampingSlip);
        const ContactForce<Wide> wideForce = contactLaw<Spring>(wideLaw, wide);
        const ContactPowers<Wide> widePower =
            contactPowers(wide.normalX, wide.normalY, wide.relativeVx, wide.relativeVy, wide.rollingSpeed,
                          wideForce.normalDamping, wideForce.tangentialForce, wideForce.springEnergyGain);
        alignas(32) double out[12][lanes];
        const Wide* fields[12] = {&wideForce.normalForce, &wideForce.tangentialForce, &wideForce.forceX,
                                        &wideForce.forceY,      &wideForce.normalDamping,   &wideForce.elasticEnergy,
                                        &wideForce.stretch,     &wideForce.springEnergyGain, &widePower.collisional,
                                        &widePower.frictional,  &wide.normalX,               &wide.overlap};
        for (int f = 0; f < 12; ++f) Ops::store(out[f], *fields[f]);

        for (int l = 0; l < lanes; ++l) {
            const RandomContact& c = contacts[first + l];
            auto in = [](double value) { return static_cast<Scalar>(value); };
            const ContactKinematics<Scalar> one{c.inContact,      in(c.normalX),      in(c.normalY),
                                                in(c.overlap),    in(c.curvature),    in(c.relativeVx),
                                                in(c.relativeVy), in(c.rollingSpeed), in(c.stretch),
                                                in(c.dampingSlip)};
            const ContactForce<Scalar> force = contactLaw<Spring>(scalarLaw, one);
            const ContactPowers<Scalar> power =
                contactPowers(one.normalX, one.normalY, one.relativeVx, one.relativeVy, one.rollingSpeed,
                              force.normalDamping, force.tangentialForce, force.springEnergyGain);
            const double expected[12] = {force.normalForce,   force.tangentialForce, force.forceX,
                                         force.forceY,        force.normalDamping,   force.elasticEnergy,
                                         force.stretch,       force.springEnergyGain, power.collisional,
                                         power.frictional,    one.normalX,           one.overlap};
            for (int f = 0; f < 12; ++f)
                ASSERT_EQ(bitsOf(out[f][l]), bitsOf(expected[f]))
                    << "output " << f << " of contact " << first + l << ": scalar " << expected[f] << ", wide "
                    << out[f][l];
            if (!c.inContact) {
                released += Spring && c.stretch != 0.0;
                continue;
            }
            firstTouches += Spring && c.stretch == 0.0 && -(c.relativeVx * c.normalX + c.relativeVy * c.normalY) > 0;
            const double kn = normalStiffness(material.stiffness, 1 / c.curvature);
            if (force.normalForce == 0 && kn * c.overlap > 0) ++clipped;
            else if (std::fabs(force.tangentialForce) == scalarLaw.friction * force.normalForce) ++sliding;
            else ++sticking;
        }
    }
    // Every branch was taken many times (so bit equality was checked on each).
    EXPECT_GT(clipped, 200);
    EXPECT_GT(sliding, 200);
    EXPECT_GT(sticking, 200);
    if (Spring) {
        EXPECT_GT(released, 200);
        EXPECT_GT(firstTouches, 200);  // the history's first step, from the touch (pair_law.h)
    }
}

TEST(ContactLaw, ScalarEqualsWideBitForBitRegularized) { expectScalarEqualsWide<false>(true); }
TEST(ContactLaw, ScalarEqualsWideBitForBitSpring) { expectScalarEqualsWide<true>(true); }
TEST(ContactLaw, ScalarEqualsWideBitForBitSpringMeasurement) { expectScalarEqualsWide<true>(false); }
// The float back ends ([numerics] precision = "float"): float and Float8 give the same bits too.
TEST(ContactLaw, FloatScalarEqualsWideBitForBitRegularized) { expectScalarEqualsWide<false, float, WideFloat>(true); }
TEST(ContactLaw, FloatScalarEqualsWideBitForBitSpring) { expectScalarEqualsWide<true, float, WideFloat>(true); }

// The wide type really is wide in an AVX2 build (else the test above compares the scalar path with itself).
TEST(ContactLaw, WideBackEndIsAvx2WhereBuilt) {
#if defined(__AVX2__)
    EXPECT_EQ(WideOps<WideDouble>::lanes, 4);
    EXPECT_EQ(WideOps<WideFloat>::lanes, 8);
#else
    GTEST_SKIP() << "built without AVX2: the law has only its scalar back end here";
#endif
}

}  // namespace
}  // namespace furrow
