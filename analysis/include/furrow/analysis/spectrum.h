// furrow analysis — power spectra of a sampled signal (the paper's Fig. 4: lift and drag fluctuations).
#pragma once

#include <complex>
#include <cstdint>
#include <vector>

namespace furrow {

/// In-place radix-2 complex FFT (size a power of two); inverse if requested (unnormalised).
void fft(std::vector<std::complex<double>>& data, bool inverse = false);

/// A one-sided power spectral density.
struct PowerSpectrum {
    std::vector<double> frequency;  ///< (unit: sqrt(g / d))
    std::vector<double> power;      ///< PSD, integrates over frequency to the variance (unit: signal² sqrt(d / g))
    int segments = 0;               ///< Welch segments averaged
    int segmentLength = 0;          ///< samples per segment
};
/// Welch estimate: Hann-windowed, 50 %-overlapping power-of-two segments, mean removed per segment.
/// sampleSpacing is the time between samples. Empty if fewer than 16 samples.
PowerSpectrum powerSpectrum(const std::vector<double>& signal, double sampleSpacing);
/// The response of a signal to a sinusoidal forcing at a known frequency: the Fourier projections of the
/// signal and of the forcing (reference) at that frequency over the last whole number of periods of the
/// samples (the oscillating plow: the lift against the imposed tip height).
struct ForcedResponse {
    double frequency = 0;          ///< f (unit: 1 / the time's unit)
    int periods = 0;               ///< whole periods projected over (0: fewer than one, nothing measured)
    double signalAmplitude = 0;    ///< |S_f|: a sinusoid B sin(2 pi f t + phi) gives B
    double referenceAmplitude = 0; ///< |R_f|
    double gain = 0;               ///< signalAmplitude / referenceAmplitude
    double phase = 0;              ///< arg S_f - arg R_f, wrapped to (-180, 180] (unit: degrees): > 0, the signal leads
};
/// time ascending (any spacing: each sample weighs half the spacing to its neighbours); samples with
/// use[i] == 0 are left out (before the forcing starts), the projection window ending at the last used one.
ForcedResponse forcedResponse(const std::vector<double>& time, const std::vector<double>& signal,
                              const std::vector<double>& reference, double frequency,
                              const std::vector<std::uint8_t>& use = {});

/// Slope of log10 P against log10 f by least squares over log-spaced bins (10 per decade) of the
/// spectrum without its zero-frequency bin. NaN-free: returns 0 if there are fewer than 3 bins.
double spectralSlope(const PowerSpectrum& spectrum);

}  // namespace furrow
