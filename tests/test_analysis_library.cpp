// The analysis library (analysis/include/furrow/analysis/) against analytic cases: exact and noisy
// lines, the block error of an AR(1) series, spectra of a sinusoid and of white noise, ratios of means,
// mu_eff estimators, the steady window's rules and the drift test.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "furrow/analysis/fit.h"
#include "furrow/analysis/friction.h"
#include "furrow/analysis/rheology.h"
#include "furrow/analysis/ripples.h"
#include "furrow/analysis/shear_band.h"
#include "furrow/analysis/spectrum.h"
#include "furrow/analysis/statistics.h"
#include "furrow/analysis/steady.h"

namespace furrow {
namespace {

TEST(LineFit, ExactLineHasZeroErrorsAndUnitRSquared) {
    const std::vector<double> x = {0, 1, 2, 3, 4}, y = {1, 3, 5, 7, 9};
    const auto fit = fitLine(x, y);
    ASSERT_TRUE(fit.valid);
    EXPECT_NEAR(fit.slope, 2.0, 1e-12);
    EXPECT_NEAR(fit.intercept, 1.0, 1e-12);
    EXPECT_NEAR(fit.slopeError, 0.0, 1e-12);
    EXPECT_NEAR(fit.interceptError, 0.0, 1e-12);
    EXPECT_NEAR(fit.rSquared, 1.0, 1e-12);
    EXPECT_EQ(fit.points, 5);
    EXPECT_EQ(fit.xLow, 0);
    EXPECT_EQ(fit.xHigh, 4);
    const std::vector<std::uint8_t> two = {1, 0, 0, 1, 0};
    EXPECT_FALSE(fitLine(x, y, two).valid);           // 3 points by default
    EXPECT_TRUE(fitLine(x, y, two, false, 2).valid);  // 2 when asked
    const std::vector<double> same = {2, 2, 2};
    EXPECT_FALSE(fitLine(same, same).valid);           // no x spread
    const std::vector<double> through = {0, 1.5, 3, 4.5, 6};
    const auto origin = fitLine(x, through, {}, true);
    ASSERT_TRUE(origin.valid);
    EXPECT_NEAR(origin.slope, 1.5, 1e-12);
    EXPECT_EQ(origin.intercept, 0.0);
}

// y = a x + b + N(0, s²): the slope's standard error is s / sqrt(sum (x - mean x)²).
TEST(LineFit, NoisyLineErrorsMatchTheirAnalyticValue) {
    std::mt19937_64 random(3);
    std::normal_distribution<double> noise(0.0, 0.5);
    std::vector<double> x, y;
    for (int i = 0; i < 2000; ++i) {
        x.push_back(0.01 * i);
        y.push_back(-1.25 * x.back() + 4 + noise(random));
    }
    const auto fit = fitLine(x, y);
    double mean = 0, spread = 0;
    for (double v : x) mean += v / x.size();
    for (double v : x) spread += (v - mean) * (v - mean);
    const double expected = 0.5 / std::sqrt(spread);
    EXPECT_NEAR(fit.slopeError, expected, 0.05 * expected);  // s estimated from 2000 residuals: ~2 %
    EXPECT_NEAR(fit.slope, -1.25, 4 * expected);
    EXPECT_NEAR(fit.intercept, 4, 4 * fit.interceptError);
}

// AR(1) x_t = phi x_{t-1} + e_t: Var(mean) = s_e² / (1 - phi)² / N for N >> the correlation time.
TEST(BlockAverage, ErrorOfAnAr1SeriesMatchesItsKnownVariance) {
    const double phi = 0.9;
    const int n = 400000, blocks = 50;
    std::mt19937_64 random(11);
    std::normal_distribution<double> noise(0.0, 1.0);
    std::vector<double> x(n);
    double v = 0;
    for (int i = 0; i < n; ++i) x[i] = v = phi * v + noise(random);
    const auto average = blockAverage(x, blocks);
    const double expected = 1.0 / (1 - phi) / std::sqrt(static_cast<double>(n));
    EXPECT_EQ(average.blocks, blocks);
    EXPECT_NEAR(average.error, expected, 0.3 * expected);  // 50 blocks: the error's own spread is ~10 %
    // The naive error (independent samples) is sqrt((1 + phi) / (1 - phi)) ~ 4.4 times too small.
    const double naive = std::sqrt(1 / (1 - phi * phi) / n);
    EXPECT_GT(average.error, 3 * naive);
}

TEST(RatioOfMeans, ExactRatiosHaveNoErrorWhateverTheEstimator) {
    std::vector<double> a, b;
    for (int i = 0; i < 1000; ++i) b.push_back(10 + std::sin(0.1 * i)), a.push_back(0.4 * b.back());
    const auto exact = ratioOfMeans(a, b, 10);
    ASSERT_TRUE(exact.valid);
    EXPECT_NEAR(exact.value, 0.4, 1e-12);
    EXPECT_NEAR(exact.error, 0.0, 1e-9);  // a ∝ b: the block fluctuations cancel in the ratio
    const auto mu = frictionRatioOfMeans(std::vector<double>(1000, 30.0), std::vector<double>(1000, 25.0),
                                         std::vector<double>(1000, 20.0), 1.0, 10);
    EXPECT_NEAR(mu.value, 0.5, 1e-12);
    const std::vector<double> load = {10, 20, 30, 40}, drag = {5, 10, 15, 20};
    const auto origin = frictionThroughOrigin(load, drag);
    ASSERT_TRUE(origin.valid);
    EXPECT_NEAR(origin.value, 0.5, 1e-12);
    EXPECT_NEAR(origin.error, 0.0, 1e-12);
}

TEST(PowerSpectrum, SinusoidPeaksAtItsFrequencyAndWhiteNoiseIsFlatAtItsVariance) {
    const double dt = 0.01, f0 = 5.0, amplitude = 2.0;
    std::vector<double> sine(8192);
    for (size_t i = 0; i < sine.size(); ++i) sine[i] = amplitude * std::sin(2 * std::numbers::pi * f0 * dt * i);
    const auto s = powerSpectrum(sine, dt);
    size_t peak = 1;
    double integral = 0;
    for (size_t k = 1; k < s.power.size(); ++k) {
        if (s.power[k] > s.power[peak]) peak = k;
        integral += s.power[k] * (s.frequency[1] - s.frequency[0]);
    }
    EXPECT_NEAR(s.frequency[peak], f0, s.frequency[1]);
    EXPECT_NEAR(integral, amplitude * amplitude / 2, 0.05 * amplitude * amplitude / 2);  // Parseval
    // White noise of variance s²: one-sided PSD 2 s² dt at every frequency, slope 0.
    std::mt19937_64 random(5);
    std::normal_distribution<double> noise(0.0, 1.5);
    std::vector<double> white(16384);
    for (double& w : white) w = noise(random);
    const auto p = powerSpectrum(white, dt);
    double mean = 0;
    for (size_t k = 1; k + 1 < p.power.size(); ++k) mean += p.power[k] / (p.power.size() - 2);
    EXPECT_NEAR(mean, 2 * 1.5 * 1.5 * dt, 0.05 * 2 * 1.5 * 1.5 * dt);
    EXPECT_NEAR(spectralSlope(p), 0.0, 0.2);
}

TEST(SteadyWindow, GivenStartEndAndAPlowNeverAtDepth) {
    std::vector<double> time, atDepth, flat;
    for (int i = 0; i < 400; ++i) time.push_back(0.1 * i), atDepth.push_back(i >= 100 ? 1 : 0), flat.push_back(1.0);
    SteadyInput input{time, atDepth, {flat}, 5.0, {}, {}};
    const auto automatic = findSteadyWindow(input);
    EXPECT_EQ(automatic.depthStart, 100u);
    EXPECT_EQ(automatic.lapEnd, 150u);  // t = 10 + 5
    EXPECT_EQ(automatic.begin, 150u);   // a constant series has no transient
    EXPECT_EQ(automatic.end, 400u);
    input.givenStart = 2.0, input.givenEnd = 30.0;
    const auto given = findSteadyWindow(input);
    EXPECT_EQ(given.begin, 20u);
    EXPECT_EQ(given.end, 301u);
    EXPECT_EQ(given.method, "given");
    std::vector<double> never(400, 0.0);
    EXPECT_FALSE(findSteadyWindow({time, never, {flat}, 5.0, {}, {}}).valid());
    EXPECT_EQ(findSteadyWindow({time, {}, {flat}, 0.0, {}, {}}).begin, 0u);  // no plow: every row
}

TEST(Drift, AGrowingSeriesDriftsAndANoisyConstantDoesNot) {
    std::mt19937_64 random(9);
    std::normal_distribution<double> noise(0.0, 1.0);
    std::vector<double> time, growing, constant;
    for (int i = 0; i < 2000; ++i) {
        time.push_back(0.01 * i);
        growing.push_back(50 + 0.5 * time.back() + noise(random));
        constant.push_back(50 + noise(random));
    }
    const auto up = driftOver(time, growing, 10);
    EXPECT_TRUE(up.significant);
    EXPECT_NEAR(up.change, 0.5 * time.back(), 4 * up.changeError);
    EXPECT_FALSE(driftOver(time, constant, 10).significant);
}

}  // namespace
// The local rheology's tensor algebra against a tensor worked by hand: sigma = [[3, 1], [1, 1]] has
// P = tr / 2 = 2, deviator [[1, 1], [1, -1]], s:s = 4, |tau| = sqrt(s:s / 2) = sqrt(2) (= half the
// difference of the principal stresses 2 + sqrt(2) and 2 - sqrt(2)), mu = sqrt(2) / 2, and the major
// axis along (1, sqrt(2) - 1), at 22.5 degrees from x.
TEST(Rheology, StressInvariantsOfAHandWorkedTensor) {
    const furrow::StressInvariants s = furrow::stressInvariants(3, 1, 1, 1);
    ASSERT_TRUE(s.valid);
    EXPECT_NEAR(s.pressure, 2.0, 1e-14);
    EXPECT_NEAR(s.shearStress, std::sqrt(2.0), 1e-14);
    EXPECT_NEAR(s.friction, std::sqrt(2.0) / 2, 1e-14);
    EXPECT_NEAR(s.principalAngle, M_PI / 8, 1e-12);
    // An asymmetric tensor with the same symmetric part: the same invariants (the couple is not shear).
    const furrow::StressInvariants a = furrow::stressInvariants(3, 0.5, 1.5, 1);
    EXPECT_NEAR(a.shearStress, std::sqrt(2.0), 1e-14);
    EXPECT_NEAR(a.pressure, 2.0, 1e-14);
    // Isotropic compression: no shear, mu = 0; tension (P < 0): not valid, mu reported 0.
    const furrow::StressInvariants iso = furrow::stressInvariants(5, 0, 0, 5);
    EXPECT_NEAR(iso.shearStress, 0.0, 1e-14);
    EXPECT_NEAR(iso.friction, 0.0, 1e-14);
    EXPECT_FALSE(furrow::stressInvariants(-1, 0, 0, -1).valid);
    // Pure shear sigma_xy = 1 on P = 1: |tau| = 1, mu = 1, the major axis at 45 degrees.
    const furrow::StressInvariants shear = furrow::stressInvariants(1, 1, 1, 1);
    EXPECT_NEAR(shear.friction, 1.0, 1e-14);
    EXPECT_NEAR(shear.principalAngle, M_PI / 4, 1e-12);
}

/// I = shear rate d / sqrt(P / rho_p): 2 * 1 / sqrt(4 / 1) = 1; and 0.5 * 1 / sqrt(2 / 0.5) = 0.25.
TEST(Rheology, InertialNumberAndTheMuOfIFit) {
    EXPECT_NEAR(furrow::inertialNumber(2, 4, 1, 1), 1.0, 1e-15);
    EXPECT_NEAR(furrow::inertialNumber(0.5, 2, 1, 0.5), 0.25, 1e-15);
    EXPECT_EQ(furrow::inertialNumber(1, 0, 1, 1), 0.0);
    // Cells on mu = 0.3 + 0.5 I with a symmetric scatter of +-0.01: mu_s = 0.3, b = 0.5.
    std::vector<double> inertial, friction;
    for (int k = 0; k < 40; ++k) {
        const double i = 0.01 * k;
        inertial.push_back(i), friction.push_back(0.3 + 0.5 * i + (k % 2 ? 0.01 : -0.01));
    }
    const furrow::MuOfIFit fit = furrow::fitMuOfI(inertial, friction);
    ASSERT_TRUE(fit.line.valid);
    EXPECT_NEAR(fit.muS(), 0.3, 2e-3);
    EXPECT_NEAR(fit.b(), 0.5, 1e-2);
    EXPECT_GT(fit.line.slopeError, 0);
}

namespace {

// A synthetic washboard: h = 5 + A sin(2 pi k x / L + phase) on N columns (power of two, so through the FFT,
// and not, through the direct transform): rms A / sqrt 2, wavelength L / k, mode amplitude A, to rounding.
TEST(Ripples, SinusoidalProfileGivesItsAmplitudeAndWavelength) {
    for (const int columns : {128, 100}) {
        const double length = 160.0, amplitude = 0.7;
        const int k = 5;
        std::vector<double> h(static_cast<size_t>(columns));
        for (int i = 0; i < columns; ++i)
            h[static_cast<size_t>(i)] = 5.0 + amplitude * std::sin(2 * std::numbers::pi * k * (i + 0.5) / columns + 0.3);
        const RippleMeasure m = measureRipples(h, length);
        EXPECT_NEAR(m.mean, 5.0, 1e-12) << columns;
        EXPECT_NEAR(m.amplitude, amplitude / std::sqrt(2.0), 1e-12) << columns;
        EXPECT_EQ(m.dominantMode, k) << columns;
        EXPECT_NEAR(m.dominantWavelength, length / k, 1e-12) << columns;
        EXPECT_NEAR(m.modeAmplitude, amplitude, 1e-10) << columns;
    }
}

// Left-out columns (the blade's window) count in neither mean nor rms; with noise added the dominant mode
// is still the sinusoid's; a flat profile has no ripple.
TEST(Ripples, MaskedNoisyAndFlatProfiles) {
    const int columns = 64;
    const double length = 64.0;
    std::vector<double> h(columns), flat(columns, 3.0);
    std::vector<std::uint8_t> use(columns, 1);
    std::mt19937 random(7);
    std::normal_distribution<double> noise(0.0, 0.05);
    for (int i = 0; i < columns; ++i) h[i] = 2.0 + 0.5 * std::cos(2 * std::numbers::pi * 4 * i / columns) + noise(random);
    for (int i = 10; i < 16; ++i) {
        h[i] = 100.0;  // a mound under the blade
        use[i] = 0;
    }
    const RippleMeasure m = measureRipples(h, length, use);
    EXPECT_EQ(m.columns, columns - 6);
    EXPECT_EQ(m.dominantMode, 4);
    EXPECT_NEAR(m.dominantWavelength, 16.0, 1e-12);
    EXPECT_NEAR(m.amplitude, 0.5 / std::sqrt(2.0), 0.03);
    const RippleMeasure none = measureRipples(flat, length);
    EXPECT_EQ(none.amplitude, 0.0);
    EXPECT_EQ(none.modeAmplitude, 0.0);
}

// A synthetic drifting washboard: lap k is h(x - k c), h two sinusoids (modes 3 and 7 of the period, so a
// band-limited profile); the drift between laps is c off the column grid, to rounding, on power-of-two
// columns (the FFT) and not (the direct transform), forward and backward, and the correlation is 1.
TEST(Ripples, DriftOfATranslatedSinusoidIsExact) {
    for (const int columns : {128, 100})
        for (const double c : {1.37, -4.21, 0.0}) {
            const double length = 96.0;
            auto profile = [&](int lap) {
                std::vector<double> h(static_cast<size_t>(columns));
                for (int i = 0; i < columns; ++i) {
                    const double x = (i + 0.5) * length / columns - lap * c;
                    h[static_cast<size_t>(i)] = 6.0 + 0.8 * std::sin(2 * std::numbers::pi * 3 * x / length + 0.4) +
                                                0.3 * std::cos(2 * std::numbers::pi * 7 * x / length);
                }
                return h;
            };
            const RippleDrift drift = rippleDrift(profile(2), profile(3), length);
            ASSERT_TRUE(drift.valid);
            EXPECT_NEAR(drift.shift, c, 1e-9) << columns << " columns, c = " << c;
            EXPECT_NEAR(drift.correlation, 1.0, 1e-9) << columns << " columns, c = " << c;
        }
    // A flat profile has no pattern to follow.
    const std::vector<double> flat(64, 2.0), wavy = [] {
        std::vector<double> h(64);
        for (int i = 0; i < 64; ++i) h[static_cast<size_t>(i)] = std::sin(2 * std::numbers::pi * i / 16.0);
        return h;
    }();
    EXPECT_FALSE(rippleDrift(flat, wavy, 64.0).valid);
}

// With grain-scale noise and the blade's window left out of both laps (the same columns: the profile is taken
// when the tip is back at its start), the drift of a ripple of wavelength 25 d is still found to a few
// tenths of a column (the phase of the mode against the noise: about 0.06 d here); unrelated profiles
// correlate weakly.
TEST(Ripples, DriftThroughNoiseAndTheBladeWindow) {
    const int columns = 128;
    const double length = 100.0, c = 2.6;
    std::mt19937 random(11);
    std::normal_distribution<double> noise(0.0, 0.05);
    std::vector<std::uint8_t> use(columns, 1);
    for (int i = 40; i < 52; ++i) use[static_cast<size_t>(i)] = 0;
    auto profile = [&](int lap) {
        std::vector<double> h(columns);
        for (int i = 0; i < columns; ++i) {
            const double x = (i + 0.5) * length / columns - lap * c;
            h[static_cast<size_t>(i)] = use[static_cast<size_t>(i)] ? 5.0 + 0.6 * std::sin(2 * std::numbers::pi * 4 * x / length) + noise(random) : 50.0;
        }
        return h;
    };
    const auto first = profile(0), second = profile(1);
    const RippleDrift drift = rippleDrift(first, second, length, use, use);
    ASSERT_TRUE(drift.valid);
    EXPECT_NEAR(drift.shift, c, 0.2);
    EXPECT_GT(drift.correlation, 0.8);
    std::vector<double> other(columns);
    for (double& h : other) h = noise(random);
    EXPECT_LT(std::fabs(rippleDrift(first, other, length).correlation), 0.4);
}

// Stacked pairs: five pairs of a pattern moving by c (two modes, so one best match per period) and one pair
// where the pattern was replaced by another (a pair whose own best match is anywhere): the stack keeps c, closer than the mean of the pairs' own shifts.
TEST(Ripples, StackedDriftOutweighsAPairThatLostThePattern) {
    const int columns = 128;
    const double length = 100.0, c = 0.9;
    std::mt19937 random(5);
    std::normal_distribution<double> noise(0.0, 0.05);
    auto pattern = [&](double shift, double phase) {
        std::vector<double> h(columns);
        for (int i = 0; i < columns; ++i) {
            const double x = (i + 0.5) * length / columns - shift;
            h[static_cast<size_t>(i)] = 0.5 * std::sin(2 * std::numbers::pi * 3 * x / length + phase) +
                                        0.3 * std::sin(2 * std::numbers::pi * 4 * x / length - phase) + noise(random);
        }
        return h;
    };
    std::vector<std::vector<double>> laps;
    for (int l = 0; l <= 5; ++l) laps.push_back(pattern(c * l, 0.0));
    laps.push_back(pattern(0.0, 2.0));  // a new pattern: this last pair's own match is far off
    std::vector<ProfilePair> pairs;
    double meanOfOwn = 0;
    for (size_t l = 1; l < laps.size(); ++l) {
        pairs.push_back({laps[l - 1], laps[l], {}, {}});
        meanOfOwn += rippleDrift(laps[l - 1], laps[l], length).shift / 6.0;
    }
    const RippleDrift stacked = stackedDrift(pairs, length);
    ASSERT_TRUE(stacked.valid);
    EXPECT_NEAR(stacked.shift, c, 0.5);
    EXPECT_LT(std::fabs(stacked.shift - c), std::fabs(meanOfOwn - c));
    EXPECT_NEAR(rippleDrift(laps[0], laps[1], length).shift, c, 0.2);  // one pair, noise 0.05: about 0.1
}

// Smoothing: a sinusoid of wavelength lambda keeps exp(-(2 pi w / lambda)^2 / 2) of its amplitude (columns
// much narrower than w: the sampled Gaussian filters as the continuous one; the cut at 4 w changes it by
// less than the 6e-5 of the tails); a left-out column keeps its
// height and is not averaged in; width 0 changes nothing.
TEST(Ripples, SmoothingFiltersAsAGaussian) {
    const int columns = 256;
    const double length = 128.0, lambda = 16.0, width = 1.5;
    std::vector<double> h(columns);
    for (int i = 0; i < columns; ++i) h[static_cast<size_t>(i)] = 4.0 + std::sin(2 * std::numbers::pi * (i + 0.5) * length / columns / lambda);
    const auto smoothed = smoothProfile(h, length, width);
    const double kept = std::exp(-0.5 * std::pow(2 * std::numbers::pi * width / lambda, 2));
    EXPECT_NEAR(measureRipples(smoothed, length).modeAmplitude, kept, 1e-4);
    EXPECT_EQ(smoothProfile(h, length, 0.0), h);
    std::vector<std::uint8_t> use(columns, 1);
    std::vector<double> step(columns, 1.0);
    for (int i = 100; i < 110; ++i) use[static_cast<size_t>(i)] = 0, step[static_cast<size_t>(i)] = 80.0;
    const auto masked = smoothProfile(step, length, width, use);
    for (int i = 0; i < columns; ++i) EXPECT_NEAR(masked[static_cast<size_t>(i)], use[static_cast<size_t>(i)] ? 1.0 : 80.0, 1e-12) << i;
}

// A response B sin(2 pi f t + phi) to a forcing A sin(2 pi f t), plus noise and a constant, sampled unevenly
// after a start: gain B / A and phase phi, over the whole periods at the end.
TEST(ForcedResponse, GainAndPhaseOfALaggingSinusoid) {
    const double f = 0.37, a = 0.5, b = 3.0, phi = -40.0 * std::numbers::pi / 180;
    std::vector<double> t, s, y;
    std::vector<std::uint8_t> use;
    std::mt19937 random(3);
    std::uniform_real_distribution<double> jitter(0.0, 0.004);
    for (double time = 0; time < 60; time += 0.02 + jitter(random)) {
        t.push_back(time);
        y.push_back(7.0 + a * std::sin(2 * std::numbers::pi * f * time));
        s.push_back(12.0 + b * std::sin(2 * std::numbers::pi * f * time + phi) + 0.05 * std::sin(2 * std::numbers::pi * 2.9 * time));
        use.push_back(time > 5.0 ? 1 : 0);
    }
    const ForcedResponse r = forcedResponse(t, s, y, f, use);
    EXPECT_EQ(r.periods, static_cast<int>(std::floor((t.back() - 5.0) * f)));
    EXPECT_NEAR(r.referenceAmplitude, a, 2e-3 * a);
    EXPECT_NEAR(r.signalAmplitude, b, 5e-3 * b);
    EXPECT_NEAR(r.gain, b / a, 1e-2 * b / a);
    EXPECT_NEAR(r.phase, -40.0, 0.5);
    EXPECT_EQ(forcedResponse(t, s, y, 0.001, use).periods, 0);
}

// An amplitude A_0 e^(sigma lap): the fit returns sigma (per lap and per unit time); lap 0 is left out.
TEST(Ripples, GrowthRateOfAnExponential) {
    std::vector<double> lap, amplitude;
    for (int k = 0; k <= 8; ++k) {
        lap.push_back(k);
        amplitude.push_back(k == 0 ? 5.0 : 0.01 * std::exp(0.35 * k));
    }
    const RippleGrowth growth = rippleGrowth(lap, amplitude, 20.0);
    ASSERT_TRUE(growth.valid);
    EXPECT_EQ(growth.laps, 8);
    EXPECT_NEAR(growth.ratePerLap, 0.35, 1e-12);
    EXPECT_NEAR(growth.ratePerTime, 0.35 / 20.0, 1e-12);
    EXPECT_NEAR(growth.rSquared, 1.0, 1e-12);
    const RippleGrowth decay = rippleGrowth(std::vector<double>{1, 2, 3, 4}, std::vector<double>{0.4, 0.2, 0.1, 0.05}, 1.0);
    EXPECT_NEAR(decay.ratePerLap, std::log(0.5), 1e-12);
    EXPECT_FALSE(rippleGrowth(std::vector<double>{1, 2}, std::vector<double>{0.1, 0.2}, 1.0).valid);
}

}  // namespace

}  // namespace furrow

// A mound carried over a bed at rest, the carried fraction a linear ramp between y = 4 and y = 9 under
// every column (cells of 0.25 d): linear interpolation is exact there, so
// the 10-90 width is 0.8 x 5 = 4 d and the centre 6.5 d, to rounding. Above the surface (y > 12) no
// material; at x < 1 the surface is at rest (not a mound column).
TEST(ShearBand, LinearRampGivesItsWidthAndCentreExactly) {
    furrow::BandGrid grid{.originX = -2.0, .originY = 0.0, .cellSize = 0.25, .nx = 24, .ny = 60};
    const double v = 4.0;
    std::vector<double> vx(static_cast<size_t>(grid.nx * grid.ny)), phi(vx.size());
    for (int j = 0; j < grid.ny; ++j)
        for (int i = 0; i < grid.nx; ++i) {
            const double y = grid.y(j), x = grid.x(i);
            const double carried = x < 1.0 ? 0.0 : std::clamp((y - 4.0) / 5.0, 0.0, 1.0);
            const size_t c = static_cast<size_t>(j * grid.nx + i);
            vx[c] = carried * v - v;  // plow frame: the bed at rest moves at -v
            phi[c] = y < 12.0 ? 0.8 : 0.0;
        }
    const furrow::ShearBand band = furrow::shearBand(grid, vx, phi, v);
    ASSERT_TRUE(band.valid());
    EXPECT_EQ(band.validColumns, 12);  // x = 1.125 ... 3.875
    EXPECT_NEAR(band.meanWidth, 4.0, 1e-12);
    EXPECT_NEAR(band.widthSpread, 0.0, 1e-12);
    EXPECT_NEAR(band.xLow, 1.125, 1e-12);
    for (const auto& column : band.columns)
        if (column.valid) {
            EXPECT_NEAR(column.centre, 6.5, 1e-12);
            EXPECT_NEAR(column.upper, 8.5, 1e-12);
            EXPECT_NEAR(column.lower, 4.5, 1e-12);
            EXPECT_NEAR(column.surface, 11.875, 1e-12);
        }
    EXPECT_NEAR(band.centreLine.slope, 0.0, 1e-12);
}

// A sharp step seen through a Gaussian kernel (an erf profile of standard deviation s) on a fine grid
// reads as kernelWidthFloor(s) = 2.563 s wide, within the interpolation error (< 0.5 % at h = s / 20);
// an inclined band (centre y = 3 + 0.5 x) gives its slope; a column of air gives no band.
TEST(ShearBand, ErfProfileReadsAsTheKernelFloorAndTheSlopeOfAnInclinedBand) {
    const double s = 1.0, v = 2.0;
    furrow::BandGrid grid{.originX = 0.0, .originY = -10.0, .cellSize = s / 20.0, .nx = 10, .ny = 600};
    std::vector<double> vx(static_cast<size_t>(grid.nx * grid.ny)), phi(vx.size(), 0.6);
    for (int j = 0; j < grid.ny; ++j)
        for (int i = 0; i < grid.nx; ++i) {
            const double centre = 3.0 + 0.5 * grid.x(i);
            const double carried = 0.5 * (1.0 + std::erf((grid.y(j) - centre) / (s * std::numbers::sqrt2)));
            vx[static_cast<size_t>(j * grid.nx + i)] = carried * v - v;
        }
    for (int j = 0; j < grid.ny; ++j) phi[static_cast<size_t>(j * grid.nx + 9)] = 0.0;  // column 9: air
    const furrow::ShearBand band = furrow::shearBand(grid, vx, phi, v);
    ASSERT_EQ(band.validColumns, 9);
    EXPECT_FALSE(band.columns[9].valid);
    EXPECT_NEAR(furrow::kernelWidthFloor(1.0), 2.5631, 1e-4);
    EXPECT_NEAR(band.meanWidth / furrow::kernelWidthFloor(s), 1.0, 0.005);
    EXPECT_NEAR(band.centreLine.slope, 0.5, 1e-3);
    EXPECT_NEAR(band.centreLine.intercept, 3.0, 1e-3);
    // Bad input is refused.
    EXPECT_THROW(furrow::shearBand(grid, vx, phi, 0.0), std::invalid_argument);
    EXPECT_THROW(furrow::shearBand(grid, std::span<const double>(vx).first(10), phi, v), std::invalid_argument);
}
