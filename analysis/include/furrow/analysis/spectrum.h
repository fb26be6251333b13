// furrow analysis — power spectra of a sampled signal (the paper's Fig. 4: lift and drag fluctuations).
#pragma once

#include <complex>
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
/// Slope of log10 P against log10 f by least squares over log-spaced bins (10 per decade) of the
/// spectrum without its zero-frequency bin. NaN-free: returns 0 if there are fewer than 3 bins.
double spectralSlope(const PowerSpectrum& spectrum);

}  // namespace furrow
