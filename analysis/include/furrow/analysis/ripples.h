// furrow analysis — washboard ripples on a periodic bed: the amplitude and dominant wavelength of one
// surface profile h(x), and the growth rate of the amplitude over laps (issue 12; docs/WASHBOARD.md).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace furrow {

/// What one profile's ripples measure.
struct RippleMeasure {
    double mean = 0;                ///< mean height over the used columns (unit: d)
    double amplitude = 0;           ///< rms of h - mean over the used columns (unit: d)
    double dominantWavelength = 0;  ///< L / k of the Fourier mode k >= 1 of largest power (unit: d); 0 if flat
    double modeAmplitude = 0;       ///< that mode's amplitude, 2 |H_k| / N (a sinusoid A sin: A) (unit: d)
    int dominantMode = 0;           ///< k: ripples per period L
    int columns = 0;                ///< used columns
};

/// Measures a periodic profile of equal columns over the period `length` (height[i] at x = (i + ½) L / N).
/// use[i] == 0 leaves column i out (the blade and its mound): it counts in neither the mean nor the rms,
/// and takes the mean in the spectrum (so it adds no power). The spectrum is the periodogram of the whole
/// period: the FFT of spectrum.h when N is a power of two, else the direct transform.
RippleMeasure measureRipples(std::span<const double> height, double length, std::span<const std::uint8_t> use = {});

/// Exponential growth of the ripple amplitude over laps: ln A = ln A_0 + sigma * lap by least squares.
struct RippleGrowth {
    double ratePerLap = 0;     ///< sigma (unit: 1 / lap); > 0 grows, < 0 decays
    double rateError = 0;      ///< standard error of sigma
    double ratePerTime = 0;    ///< sigma / lap time (unit: sqrt(g / d))
    double rSquared = 0;
    int laps = 0;              ///< laps in the fit
    bool valid = false;        ///< three or more laps with a positive amplitude
};

/// Fits laps [firstLap, ...] (lap numbers and their amplitudes; a non-positive amplitude is left out).
RippleGrowth rippleGrowth(std::span<const double> lap, std::span<const double> amplitude, double lapTime, double firstLap = 1);

}  // namespace furrow
