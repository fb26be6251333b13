// furrow — run outputs: the time-series columns, statistics (steady state, block averages, spectra),
// VTK polydata snapshots, and atomic file writing.
#pragma once

#include <complex>
#include <cstdint>
#include <string>
#include <vector>

#include "furrow/state.h"
#include "furrow/world.h"

namespace furrow {

/// One timeseries.csv column: its header name and the Observables field it comes from.
struct TimeseriesColumn {
    const char* name;
    double (*value)(const Observables&);
};
/// The columns of timeseries.csv, in order (time and step first).
const std::vector<TimeseriesColumn>& timeseriesColumns();
/// The header line of timeseries.csv (no newline).
std::string timeseriesHeader();
/// One row of timeseries.csv (no newline); doubles with 17 significant digits so they read back exactly.
std::string timeseriesRow(const Observables& o);

/// Writes content to path atomically (path.partial, flushed and fsynced, then renamed).
/// Throws std::runtime_error naming the path on failure.
void writeFileAtomic(const std::string& path, const std::string& content);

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

/// Mean and block-averaged standard error of a series (blocks of equal length, the tail dropped).
struct BlockAverage {
    double mean = 0;
    double error = 0;  ///< standard deviation of the block means / sqrt(blocks)
    int blocks = 0;
    std::int64_t samples = 0;
};
BlockAverage blockAverage(const std::vector<double>& values, int blocks);

/// MSER-5 truncation point: the index (a multiple of 5) minimising the variance of the remaining mean,
/// searched over the first half of the series. 0 for short series.
size_t mserTruncation(const std::vector<double>& values);

/// Contacts per body (grains, floor and plow disks, plus the flat wall) from positions and radii.
std::vector<std::int32_t> contactCounts(const State& state, double length, bool flatWall);

/// A VTK XML polydata file (ASCII) of every body, grains in id order: points, radius, velocity, spin,
/// contact count, id and kind (0 grain, 1 floor grain, 2 plow disk).
std::string vtpText(const State& state, double length, bool flatWall);

}  // namespace furrow
