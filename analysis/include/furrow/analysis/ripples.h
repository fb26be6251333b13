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

/// The profile smoothed by a Gaussian of standard deviation `width` (unit: d) on the periodic bed, over the
/// used columns only (normalised convolution: a left-out column neither contributes nor is filled in; it
/// keeps its own height). width <= 0: the profile as it is. The column-top profile of a grain bed has
/// grain-scale noise (about half a grain at every column) that a width of one or two grains removes while a
/// ripple of wavelength lambda keeps exp(-(2 pi width / lambda)^2 / 2) of its amplitude.
std::vector<double> smoothProfile(std::span<const double> height, double length, double width,
                                  std::span<const std::uint8_t> use = {});

/// How far the pattern moved between two profiles of the same periodic bed (the ripples' drift).
struct RippleDrift {
    double shift = 0;        ///< s in (-L/2, L/2]: `next` is best matched by `previous` moved by s along +x (unit: d)
    double correlation = 0;  ///< the normalised cross-correlation at s: 1, the same pattern moved; near 0, unrelated
    bool valid = false;      ///< both profiles vary over their used columns
};

/// The shift s that best matches `next` with `previous` moved by s: the maximum over s of the normalised
/// correlation, over the columns used in both profiles, of previous(x) with next(x + s), next read between
/// its columns by its trigonometric interpolant (modes 1 .. N/2 - 1: the Nyquist mode has no phase to
/// follow; its left-out columns filled in linearly first). The compared columns stay the same for every s,
/// so the blade's window draws no match to s = 0. Found off the column grid: from the best column, golden
/// section, then the root of the match's derivative. A band-limited profile moved as a whole, no column
/// left out, gives s to rounding. Shifts that differ by a whole wavelength are the same match: a pattern of
/// one wavelength lambda reads its drift modulo lambda, the nearest to zero.
RippleDrift rippleDrift(std::span<const double> previous, std::span<const double> next, double length,
                        std::span<const std::uint8_t> usePrevious = {}, std::span<const std::uint8_t> useNext = {});

/// Two consecutive profiles (and the columns used in each: empty, all).
struct ProfilePair {
    std::span<const double> previous, next;
    std::span<const std::uint8_t> usePrevious, useNext;
};

/// One drift for several pairs of profiles (consecutive laps): the shift s maximising the mean over the
/// pairs of their match r(s) (rippleDrift's), with that mean as the correlation. A stacked correlation: a
/// pair whose own best match jumps to a neighbouring ripple (the pattern changed between the laps) moves
/// the stack's maximum much less than it moves the mean of the pairs' own shifts. Every pair on the same
/// columns and period; invalid if any pair is (a flat profile).
RippleDrift stackedDrift(std::span<const ProfilePair> pairs, double length);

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
