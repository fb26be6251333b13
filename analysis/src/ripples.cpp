// furrow analysis — ripple amplitude, dominant wavelength and growth rate (see ripples.h).
#include "furrow/analysis/ripples.h"

#include <cmath>
#include <complex>
#include <numbers>

#include "furrow/analysis/fit.h"
#include "furrow/analysis/spectrum.h"

namespace furrow {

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
    std::vector<std::complex<double>> modes(n);
    for (size_t i = 0; i < n; ++i) modes[i] = used(i) ? height[i] - m.mean : 0.0;
    if ((n & (n - 1)) == 0) {
        fft(modes);
    } else {
        std::vector<std::complex<double>> direct(n);
        for (size_t k = 0; k <= n / 2; ++k)
            for (size_t i = 0; i < n; ++i)
                direct[k] += modes[i] * std::polar(1.0, -2 * std::numbers::pi * static_cast<double>(k * i % n) / static_cast<double>(n));
        modes = direct;
    }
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
