// furrow analysis — Welch power spectra and their log-log slope (see spectrum.h).
#include "furrow/analysis/spectrum.h"

#include "furrow/analysis/fit.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace furrow {

void fft(std::vector<std::complex<double>>& data, bool inverse) {
    const size_t n = data.size();
    if (n < 2) return;
    if ((n & (n - 1)) != 0) throw std::invalid_argument("fft: size must be a power of two");
    // Bit-reversal permutation, then iterative Cooley–Tukey butterflies.
    for (size_t i = 1, j = 0; i < n; ++i) {
        size_t bit = n >> 1;
        for (; j & bit; bit >>= 1) j ^= bit;
        j ^= bit;
        if (i < j) std::swap(data[i], data[j]);
    }
    for (size_t width = 2; width <= n; width <<= 1) {
        const double angle = (inverse ? 2 : -2) * std::numbers::pi / static_cast<double>(width);
        for (size_t start = 0; start < n; start += width)
            for (size_t k = 0; k < width / 2; ++k) {
                // Twiddle computed directly (not by repeated multiplication) to keep the error at O(eps).
                const std::complex<double> w(std::cos(angle * static_cast<double>(k)), std::sin(angle * static_cast<double>(k)));
                const auto a = data[start + k];
                const auto b = data[start + k + width / 2] * w;
                data[start + k] = a + b;
                data[start + k + width / 2] = a - b;
            }
    }
}

PowerSpectrum powerSpectrum(const std::vector<double>& signal, double sampleSpacing) {
    PowerSpectrum result;
    if (signal.size() < 16 || !(sampleSpacing > 0)) return result;
    // Segments of the largest power of two not above a quarter of the series (at least 16 samples),
    // so that several segments are averaged.
    size_t length = 16;
    while (length * 2 <= std::max<size_t>(16, signal.size() / 4)) length *= 2;
    if (length > signal.size()) length = signal.size() & ~size_t{15};
    while ((length & (length - 1)) != 0) length &= length - 1;
    const size_t hop = length / 2;
    std::vector<double> window(length);
    double windowPower = 0;
    for (size_t i = 0; i < length; ++i) {
        window[i] = 0.5 - 0.5 * std::cos(2 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(length));
        windowPower += window[i] * window[i];
    }
    const size_t bins = length / 2 + 1;
    result.power.assign(bins, 0.0);
    std::vector<std::complex<double>> buffer(length);
    for (size_t start = 0; start + length <= signal.size(); start += hop) {
        double mean = 0;
        for (size_t i = 0; i < length; ++i) mean += signal[start + i];
        mean /= static_cast<double>(length);
        for (size_t i = 0; i < length; ++i) buffer[i] = (signal[start + i] - mean) * window[i];
        fft(buffer);
        for (size_t k = 0; k < bins; ++k) {
            // One-sided PSD: |X_k|² dt / sum(w²), doubled except at DC and Nyquist.
            const double scale = (k == 0 || k == length / 2) ? 1.0 : 2.0;
            result.power[k] += scale * std::norm(buffer[k]) * sampleSpacing / windowPower;
        }
        ++result.segments;
    }
    for (auto& p : result.power) p /= std::max(1, result.segments);
    result.frequency.resize(bins);
    for (size_t k = 0; k < bins; ++k) result.frequency[k] = static_cast<double>(k) / (static_cast<double>(length) * sampleSpacing);
    result.segmentLength = static_cast<int>(length);
    return result;
}

ForcedResponse forcedResponse(const std::vector<double>& time, const std::vector<double>& signal,
                              const std::vector<double>& reference, double frequency, const std::vector<std::uint8_t>& use) {
    ForcedResponse r;
    r.frequency = frequency;
    const size_t n = std::min({time.size(), signal.size(), reference.size()});
    if (!(frequency > 0) || n < 3) return r;
    size_t first = n;
    for (size_t i = 0; i < n; ++i)
        if (use.empty() || use[i]) {
            first = i;
            break;
        }
    if (first >= n) return r;
    const double end = time[n - 1], period = 1.0 / frequency;
    r.periods = static_cast<int>(std::floor((end - time[first]) / period + 1e-9));
    if (r.periods < 1) return r;
    const double start = end - r.periods * period;
    // Trapezoidal projections over [start, end] (the window's first sample weighs from itself on).
    const double omega = 2 * std::numbers::pi * frequency;
    std::complex<double> s(0, 0), ref(0, 0);
    for (size_t i = first; i + 1 < n; ++i) {
        if (time[i + 1] <= start) continue;
        const double t0 = std::max(time[i], start), t1 = time[i + 1], h = t1 - t0;
        const double weight = time[i] >= start ? 1.0 : (t1 - start) / (time[i + 1] - time[i]);
        const double s0 = time[i] >= start ? signal[i] : signal[i] + (1 - weight) * (signal[i + 1] - signal[i]);
        const double r0 = time[i] >= start ? reference[i] : reference[i] + (1 - weight) * (reference[i + 1] - reference[i]);
        const std::complex<double> e0 = std::polar(1.0, -omega * t0), e1 = std::polar(1.0, -omega * t1);
        s += 0.5 * h * (s0 * e0 + signal[i + 1] * e1);
        ref += 0.5 * h * (r0 * e0 + reference[i + 1] * e1);
    }
    const double scale = 2.0 / (r.periods * period);
    s *= scale;
    ref *= scale;
    r.signalAmplitude = std::abs(s);
    r.referenceAmplitude = std::abs(ref);
    r.gain = r.referenceAmplitude > 0 ? r.signalAmplitude / r.referenceAmplitude : 0.0;
    double phase = (std::arg(s) - std::arg(ref)) * 180.0 / std::numbers::pi;
    while (phase > 180) phase -= 360;
    while (phase <= -180) phase += 360;
    r.phase = phase;
    return r;
}

double spectralSlope(const PowerSpectrum& spectrum) {
    // Average log P in log-spaced frequency bins first, so the many high-frequency points do not dominate.
    if (spectrum.frequency.size() < 4) return 0.0;
    const double f0 = spectrum.frequency[1];
    std::vector<double> sumLogP, sumLogF;
    std::vector<int> count;
    for (size_t k = 1; k < spectrum.frequency.size(); ++k) {
        if (!(spectrum.power[k] > 0)) continue;
        const auto bin = static_cast<size_t>(std::floor(10.0 * std::log10(spectrum.frequency[k] / f0)));
        if (bin >= count.size()) {
            count.resize(bin + 1, 0);
            sumLogP.resize(bin + 1, 0.0);
            sumLogF.resize(bin + 1, 0.0);
        }
        sumLogP[bin] += std::log10(spectrum.power[k]);
        sumLogF[bin] += std::log10(spectrum.frequency[k]);
        ++count[bin];
    }
    std::vector<double> logF, logP;
    for (size_t b = 0; b < count.size(); ++b) {
        if (count[b] == 0) continue;
        logF.push_back(sumLogF[b] / count[b]);
        logP.push_back(sumLogP[b] / count[b]);
    }
    const LineFit fit = fitLine(logF, logP, {}, false, 3);
    return fit.valid ? fit.slope : 0.0;
}

}  // namespace furrow
