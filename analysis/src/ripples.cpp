// furrow analysis — ripple amplitude, dominant wavelength and growth rate (see ripples.h).
#include "furrow/analysis/ripples.h"

#include <cmath>
#include <complex>
#include <numbers>
#include <utility>

#include "furrow/analysis/fit.h"
#include "furrow/analysis/spectrum.h"

namespace furrow {

namespace {

/// The discrete Fourier transform of a periodic profile: the FFT of spectrum.h when N is a power of two,
/// else the direct transform (modes 0 .. N/2 only).
std::vector<std::complex<double>> fourierModes(std::vector<std::complex<double>> values) {
    const size_t n = values.size();
    if ((n & (n - 1)) == 0) {
        fft(values);
        return values;
    }
    std::vector<std::complex<double>> direct(n);
    for (size_t k = 0; k <= n / 2; ++k)
        for (size_t i = 0; i < n; ++i)
            direct[k] += values[i] * std::polar(1.0, -2 * std::numbers::pi * static_cast<double>(k * i % n) / static_cast<double>(n));
    return direct;
}

}  // namespace

std::vector<double> smoothProfile(std::span<const double> height, double length, double width, std::span<const std::uint8_t> use) {
    std::vector<double> out(height.begin(), height.end());
    const size_t n = height.size();
    if (!(width > 0) || n == 0) return out;
    auto used = [&](size_t i) { return (use.empty() || use[i] != 0) && std::isfinite(height[i]); };
    const double spacing = length / static_cast<double>(n);
    // The Gaussian cut at 4 widths (or half the period) and renormalised over the used columns it covers.
    const int reach = static_cast<int>(std::min(std::ceil(4 * width / spacing), std::floor((static_cast<double>(n) - 1) / 2)));
    std::vector<double> kernel(static_cast<size_t>(reach) + 1);
    for (int j = 0; j <= reach; ++j) kernel[static_cast<size_t>(j)] = std::exp(-0.5 * (j * spacing / width) * (j * spacing / width));
    for (size_t i = 0; i < n; ++i) {
        if (!used(i)) continue;
        double weighted = 0, weights = 0;
        for (int j = -reach; j <= reach; ++j) {
            const size_t c = (i + static_cast<size_t>(j + static_cast<int>(n))) % n;  // reach < N: j + N > 0
            if (!used(c)) continue;
            const double w = kernel[static_cast<size_t>(std::abs(j))];
            weighted += w * height[c];
            weights += w;
        }
        out[i] = weighted / weights;
    }
    return out;
}

RippleDrift rippleDrift(std::span<const double> previous, std::span<const double> next, double length,
                        std::span<const std::uint8_t> usePrevious, std::span<const std::uint8_t> useNext) {
    RippleDrift drift;
    const size_t n = previous.size();
    if (n < 4 || next.size() != n || !(length > 0)) return drift;
    auto usedIn = [](std::span<const double> h, std::span<const std::uint8_t> use, size_t i) {
        return (use.empty() || use[i] != 0) && std::isfinite(h[i]);
    };
    // The columns compared: road in both laps (the blade's window is left out; in a run it is the same
    // columns each lap, so a fixed set: the overlap does not change with s and draws no match to s = 0).
    std::vector<size_t> common;
    for (size_t i = 0; i < n; ++i)
        if (usedIn(previous, usePrevious, i) && usedIn(next, useNext, i)) common.push_back(i);
    if (common.size() < 4) return drift;
    double previousMean = 0;
    for (size_t i : common) previousMean += previous[i];
    previousMean /= static_cast<double>(common.size());
    double previousSquares = 0;
    for (size_t i : common) previousSquares += (previous[i] - previousMean) * (previous[i] - previousMean);
    // `next` as a function of x: its left-out columns filled in linearly between the used ones around them
    // (periodic), then the trigonometric interpolant of modes 1 .. N/2 - 1 (the Nyquist mode has no phase).
    std::vector<double> filled(next.begin(), next.end());
    std::vector<size_t> used;
    for (size_t i = 0; i < n; ++i)
        if (usedIn(next, useNext, i)) used.push_back(i);
    for (size_t u = 0; u < used.size(); ++u) {
        const size_t from = used[u], to = used[(u + 1) % used.size()];
        const size_t gap = (to + n - from) % n;
        for (size_t j = 1; j < gap; ++j)
            filled[(from + j) % n] = next[from] + (next[to] - next[from]) * static_cast<double>(j) / static_cast<double>(gap);
    }
    std::vector<std::complex<double>> values(n);
    for (size_t i = 0; i < n; ++i) values[i] = filled[i];
    const auto q = fourierModes(std::move(values));
    const size_t modes = (n - 1) / 2;
    const double wavenumber = 2 * std::numbers::pi / length, spacing = length / static_cast<double>(n);
    // The interpolant's coefficients and each compared column's phase factors e^(i w_k x_i), once.
    std::vector<std::complex<double>> coefficient(modes + 1), shifted(modes + 1), phase(common.size() * (modes + 1));
    for (size_t k = 1; k <= modes; ++k) coefficient[k] = q[k] * (2.0 / static_cast<double>(n));
    for (size_t c = 0; c < common.size(); ++c)
        for (size_t k = 1; k <= modes; ++k)  // the transform's phase origin: column 0
            phase[c * (modes + 1) + k] = std::polar(1.0, 2 * std::numbers::pi * static_cast<double>(k * common[c] % n) / static_cast<double>(n));
    // For shift s: numerator N = sum p_i q(x_i + s), the variance V of q(x_i + s) over the columns, and their
    // derivatives; the match is r(s) = N / sqrt(P V), maximal where 2 N' V - N V' = 0.
    struct Match {
        double numerator = 0, variance = 0, numeratorSlope = 0, varianceSlope = 0;
    };
    std::vector<double> value(common.size()), slope(common.size());
    auto evaluate = [&](double s) {
        Match m;
        double mean = 0, meanSlope = 0;
        for (size_t k = 1; k <= modes; ++k) shifted[k] = coefficient[k] * std::polar(1.0, wavenumber * static_cast<double>(k) * s);
        for (size_t c = 0; c < common.size(); ++c) {
            const std::complex<double>* at = &phase[c * (modes + 1)];
            double v = 0, dv = 0;
            for (size_t k = 1; k <= modes; ++k) {
                const std::complex<double> term = shifted[k] * at[k];
                v += term.real();
                dv -= wavenumber * static_cast<double>(k) * term.imag();
            }
            value[c] = v, slope[c] = dv;
            mean += v, meanSlope += dv;
        }
        mean /= static_cast<double>(common.size()), meanSlope /= static_cast<double>(common.size());
        for (size_t c = 0; c < common.size(); ++c) {
            const double p = previous[common[c]] - previousMean;
            m.numerator += p * value[c];
            m.numeratorSlope += p * slope[c];
            m.variance += (value[c] - mean) * (value[c] - mean);
            m.varianceSlope += 2 * (value[c] - mean) * (slope[c] - meanSlope);
        }
        return m;
    };
    auto match = [&](const Match& m) { return m.variance > 0 ? m.numerator / std::sqrt(previousSquares * m.variance) : -2.0; };
    if (!(previousSquares > 0)) return drift;
    // The best column shift, then the maximum of r within one column of it: golden section, then the root of
    // 2 N' V - N V' by secant steps (the golden section leaves the shift at the square root of the rounding).
    double best = -1e300, bestShift = 0;
    for (size_t j = 0; j < n; ++j) {
        const double s = static_cast<double>(j) * spacing, r = match(evaluate(s));
        if (r > best) best = r, bestShift = s;
    }
    if (!(best > -2.0)) return drift;
    double low = bestShift - spacing, high = bestShift + spacing;
    const double golden = (std::sqrt(5.0) - 1) / 2;
    double a = high - golden * (high - low), b = low + golden * (high - low);
    double ra = match(evaluate(a)), rb = match(evaluate(b));
    for (int iteration = 0; iteration < 80 && high - low > 1e-3 * spacing; ++iteration) {
        if (ra > rb) {
            high = b, b = a, rb = ra;
            a = high - golden * (high - low), ra = match(evaluate(a));
        } else {
            low = a, a = b, ra = rb;
            b = low + golden * (high - low), rb = match(evaluate(b));
        }
    }
    auto stationarity = [&](double s) {
        const Match m = evaluate(s);
        return 2 * m.numeratorSlope * m.variance - m.numerator * m.varianceSlope;
    };
    double shift = 0.5 * (low + high);
    double s0 = low, s1 = high, h0 = stationarity(s0), h1 = stationarity(s1);
    // The golden section stops at a thousandth of a column (the match is flat at its top: finer, rounding
    // picks the side); widen until the derivative changes sign across the bracket.
    for (int widen = 0; widen < 12 && !(h0 > 0 && h1 < 0); ++widen) {
        const double half = high - low;
        s0 = std::max(bestShift - spacing, s0 - half), s1 = std::min(bestShift + spacing, s1 + half);
        h0 = stationarity(s0), h1 = stationarity(s1);
        low = s0, high = s1;
    }
    if (h0 > 0 && h1 < 0) {
        // A sign change brackets the maximum: secant steps kept inside the bracket (regula falsi, Illinois).
        int side = 0;
        for (int iteration = 0; iteration < 60 && s1 - s0 > 1e-15 * length; ++iteration) {
            const double s = (s0 * h1 - s1 * h0) / (h1 - h0), hs = stationarity(s);
            if (hs == 0) {
                s0 = s1 = s;
                break;
            }
            if (hs > 0) {
                s0 = s, h0 = hs;
                if (side == -1) h1 *= 0.5;
                side = -1;
            } else {
                s1 = s, h1 = hs;
                if (side == 1) h0 *= 0.5;
                side = 1;
            }
        }
        shift = 0.5 * (s0 + s1);
    }
    const double peak = match(evaluate(shift));
    shift -= length * std::round(shift / length);
    if (shift <= -0.5 * length) shift += length;
    drift.shift = shift;
    drift.correlation = peak;
    drift.valid = true;
    return drift;
}

RippleMeasure measureRipples(std::span<const double> height, double length, std::span<const std::uint8_t> use) {
    RippleMeasure m;
    const size_t n = height.size();
    auto used = [&](size_t i) { return (use.empty() || use[i] != 0) && std::isfinite(height[i]); };
    double sum = 0;
    for (size_t i = 0; i < n; ++i)
        if (used(i)) {
            sum += height[i];
            ++m.columns;
        }
    if (m.columns == 0 || n < 4) return m;
    m.mean = sum / m.columns;
    double squares = 0;
    for (size_t i = 0; i < n; ++i)
        if (used(i)) squares += (height[i] - m.mean) * (height[i] - m.mean);
    m.amplitude = std::sqrt(squares / m.columns);

    // Periodogram of the whole period (the profile is periodic: no window, modes k = 1 .. N/2).
    std::vector<std::complex<double>> deviation(n);
    for (size_t i = 0; i < n; ++i) deviation[i] = used(i) ? height[i] - m.mean : 0.0;
    const std::vector<std::complex<double>> modes = fourierModes(std::move(deviation));
    double best = 0;
    for (size_t k = 1; k <= n / 2; ++k) {
        const double power = std::norm(modes[k]);
        if (power > best) {
            best = power;
            m.dominantMode = static_cast<int>(k);
        }
    }
    if (m.dominantMode > 0) {
        m.dominantWavelength = length / m.dominantMode;
        // A sin has |H_k| = A N / 2 (at the Nyquist mode, A N).
        const double scale = static_cast<size_t>(m.dominantMode) * 2 == n ? 1.0 : 2.0;
        m.modeAmplitude = scale * std::sqrt(best) / static_cast<double>(n);
    }
    return m;
}

RippleGrowth rippleGrowth(std::span<const double> lap, std::span<const double> amplitude, double lapTime, double firstLap) {
    RippleGrowth growth;
    std::vector<double> x, y;
    for (size_t i = 0; i < lap.size() && i < amplitude.size(); ++i)
        if (lap[i] >= firstLap && amplitude[i] > 0 && std::isfinite(amplitude[i])) {
            x.push_back(lap[i]);
            y.push_back(std::log(amplitude[i]));
        }
    const LineFit fit = fitLine(x, y, {}, false, 3);
    growth.laps = static_cast<int>(x.size());
    if (!fit.valid) return growth;
    growth.valid = true;
    growth.ratePerLap = fit.slope;
    growth.rateError = fit.slopeError;
    growth.rSquared = fit.rSquared;
    growth.ratePerTime = lapTime > 0 ? fit.slope / lapTime : 0.0;
    return growth;
}

}  // namespace furrow
