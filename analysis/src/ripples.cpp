// furrow analysis — ripple amplitude, dominant wavelength and growth rate (see ripples.h).
#include "furrow/analysis/ripples.h"

#include <algorithm>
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

namespace {

/// The match of one pair of profiles as a function of the shift s: r(s), the normalised correlation over
/// the columns used in both of previous(x) with next(x + s), next read between its columns by its
/// trigonometric interpolant (see rippleDrift), and r'(s).
class ProfileMatch {
public:
    ProfileMatch(const ProfilePair& pair, double length) {
        const size_t n = pair.previous.size();
        if (n < 4 || pair.next.size() != n || !(length > 0)) return;
        auto usedIn = [](std::span<const double> h, std::span<const std::uint8_t> use, size_t i) {
            return (use.empty() || use[i] != 0) && std::isfinite(h[i]);
        };
        // The columns compared: road in both laps (in a run the blade's window is the same columns each lap,
        // so a fixed set: the overlap does not change with s and draws no match to s = 0).
        std::vector<size_t> common;
        for (size_t i = 0; i < n; ++i)
            if (usedIn(pair.previous, pair.usePrevious, i) && usedIn(pair.next, pair.useNext, i)) common.push_back(i);
        if (common.size() < 4) return;
        double mean = 0;
        for (size_t i : common) mean += pair.previous[i];
        mean /= static_cast<double>(common.size());
        for (size_t i : common) {
            previous_.push_back(pair.previous[i] - mean);
            previousSquares_ += previous_.back() * previous_.back();
        }
        if (!(previousSquares_ > 0)) return;
        // `next` as a function of x: its left-out columns filled in linearly between the used ones around
        // them (periodic), then the interpolant of modes 1 .. N/2 - 1 (the Nyquist mode has no phase).
        std::vector<double> filled(pair.next.begin(), pair.next.end());
        std::vector<size_t> used;
        for (size_t i = 0; i < n; ++i)
            if (usedIn(pair.next, pair.useNext, i)) used.push_back(i);
        for (size_t u = 0; u < used.size(); ++u) {
            const size_t from = used[u], to = used[(u + 1) % used.size()];
            const size_t gap = (to + n - from) % n;
            for (size_t j = 1; j < gap; ++j)
                filled[(from + j) % n] = pair.next[from] + (pair.next[to] - pair.next[from]) * static_cast<double>(j) / static_cast<double>(gap);
        }
        std::vector<std::complex<double>> values(n);
        for (size_t i = 0; i < n; ++i) values[i] = filled[i];
        const auto q = fourierModes(std::move(values));
        modes_ = (n - 1) / 2;
        wavenumber_ = 2 * std::numbers::pi / length;
        coefficient_.assign(modes_ + 1, 0.0);
        shifted_.assign(modes_ + 1, 0.0);
        for (size_t k = 1; k <= modes_; ++k) coefficient_[k] = q[k] * (2.0 / static_cast<double>(n));
        // Each compared column's phase factors e^(i w_k x_i), once (the transform's phase origin: column 0).
        phase_.resize(common.size() * (modes_ + 1));
        for (size_t c = 0; c < common.size(); ++c)
            for (size_t k = 1; k <= modes_; ++k)
                phase_[c * (modes_ + 1) + k] = std::polar(1.0, 2 * std::numbers::pi * static_cast<double>(k * common[c] % n) / static_cast<double>(n));
        value_.resize(common.size());
        slope_.resize(common.size());
        valid_ = true;
    }
    bool valid() const { return valid_; }

    /// r(s) and r'(s): r = N / sqrt(P V) with N = sum p_i q(x_i + s), V the variance sum of q(x_i + s).
    double match(double s, double& derivative) {
        derivative = 0;
        for (size_t k = 1; k <= modes_; ++k) shifted_[k] = coefficient_[k] * std::polar(1.0, wavenumber_ * static_cast<double>(k) * s);
        const size_t columns = previous_.size();
        double mean = 0, meanSlope = 0;
        for (size_t c = 0; c < columns; ++c) {
            const std::complex<double>* at = &phase_[c * (modes_ + 1)];
            double v = 0, dv = 0;
            for (size_t k = 1; k <= modes_; ++k) {
                const std::complex<double> term = shifted_[k] * at[k];
                v += term.real();
                dv -= wavenumber_ * static_cast<double>(k) * term.imag();
            }
            value_[c] = v, slope_[c] = dv;
            mean += v, meanSlope += dv;
        }
        mean /= static_cast<double>(columns), meanSlope /= static_cast<double>(columns);
        double numerator = 0, numeratorSlope = 0, variance = 0, varianceSlope = 0;
        for (size_t c = 0; c < columns; ++c) {
            numerator += previous_[c] * value_[c];
            numeratorSlope += previous_[c] * slope_[c];
            variance += (value_[c] - mean) * (value_[c] - mean);
            varianceSlope += 2 * (value_[c] - mean) * (slope_[c] - meanSlope);
        }
        if (!(variance > 0)) return 0.0;
        const double root = std::sqrt(previousSquares_ * variance);
        derivative = (numeratorSlope - 0.5 * numerator * varianceSlope / variance) / root;
        return numerator / root;
    }

private:
    bool valid_ = false;
    std::vector<double> previous_;  // previous - its mean, on the compared columns
    double previousSquares_ = 0;
    size_t modes_ = 0;
    double wavenumber_ = 0;
    std::vector<std::complex<double>> coefficient_, shifted_, phase_;
    std::vector<double> value_, slope_;
};

/// The shift maximising the mean match of the pairs (all valid, same columns and length).
RippleDrift maximizeMatch(std::vector<ProfileMatch>& matches, size_t columns, double length) {
    RippleDrift drift;
    if (matches.empty()) return drift;
    auto mean = [&](double s, double& derivative) {
        double sum = 0, slopes = 0, slope = 0;
        for (auto& m : matches) sum += m.match(s, slope), slopes += slope;
        derivative = slopes / static_cast<double>(matches.size());
        return sum / static_cast<double>(matches.size());
    };
    double slope = 0;
    // The best column shift, then the maximum within one column of it: golden section to a thousandth of a
    // column (the match is flat at its top: finer, rounding picks the side), then the root of r' by
    // regula falsi (Illinois) to rounding.
    const double spacing = length / static_cast<double>(columns);
    double best = -1e300, bestShift = 0;
    for (size_t j = 0; j < columns; ++j) {
        const double s = static_cast<double>(j) * spacing, r = mean(s, slope);
        if (r > best) best = r, bestShift = s;
    }
    double low = bestShift - spacing, high = bestShift + spacing;
    const double golden = (std::sqrt(5.0) - 1) / 2;
    double a = high - golden * (high - low), b = low + golden * (high - low);
    double ra = mean(a, slope), rb = mean(b, slope);
    for (int iteration = 0; iteration < 80 && high - low > 1e-3 * spacing; ++iteration) {
        if (ra > rb) {
            high = b, b = a, rb = ra;
            a = high - golden * (high - low), ra = mean(a, slope);
        } else {
            low = a, a = b, ra = rb;
            b = low + golden * (high - low), rb = mean(b, slope);
        }
    }
    double shift = 0.5 * (low + high);
    double s0 = low, s1 = high, h0 = 0, h1 = 0;
    mean(s0, h0), mean(s1, h1);
    for (int widen = 0; widen < 12 && !(h0 > 0 && h1 < 0); ++widen) {
        const double half = s1 - s0;
        s0 = std::max(bestShift - spacing, s0 - half), s1 = std::min(bestShift + spacing, s1 + half);
        mean(s0, h0), mean(s1, h1);
    }
    if (h0 > 0 && h1 < 0) {
        int side = 0;
        for (int iteration = 0; iteration < 60 && s1 - s0 > 1e-15 * length; ++iteration) {
            const double s = (s0 * h1 - s1 * h0) / (h1 - h0);
            double hs = 0;
            mean(s, hs);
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
    drift.correlation = mean(shift, slope);
    shift -= length * std::round(shift / length);
    if (shift <= -0.5 * length) shift += length;
    drift.shift = shift;
    drift.valid = true;
    return drift;
}

}  // namespace

RippleDrift stackedDrift(std::span<const ProfilePair> pairs, double length) {
    std::vector<ProfileMatch> matches;
    for (const auto& pair : pairs) {
        ProfileMatch match(pair, length);
        if (!match.valid()) return {};
        matches.push_back(std::move(match));
    }
    return maximizeMatch(matches, pairs.empty() ? 0 : pairs.front().previous.size(), length);
}

RippleDrift rippleDrift(std::span<const double> previous, std::span<const double> next, double length,
                        std::span<const std::uint8_t> usePrevious, std::span<const std::uint8_t> useNext) {
    const ProfilePair pair{previous, next, usePrevious, useNext};
    return stackedDrift(std::span<const ProfilePair>(&pair, 1), length);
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
