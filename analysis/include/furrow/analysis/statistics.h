// furrow analysis — statistics of a correlated time series: block averages and errors, the MSER-5
// truncation of an initial transient.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace furrow {

/// Mean and block-averaged standard error of a series (blocks of equal length, the tail dropped).
struct BlockAverage {
    double mean = 0;
    double error = 0;  ///< standard deviation of the block means / sqrt(blocks)
    int blocks = 0;
    std::int64_t samples = 0;
};
BlockAverage blockAverage(const std::vector<double>& values, int blocks);

/// A ratio of two means <a> / <b> with the standard error of the ratio, propagated to first order from
/// the block means of a and b (their variances and covariance over blocks consecutive blocks).
struct RatioOfMeans {
    double value = 0;
    double error = 0;
    int blocks = 0;
    bool valid = false;  ///< <b> != 0
};
RatioOfMeans ratioOfMeans(const std::vector<double>& numerator, const std::vector<double>& denominator, int blocks);

/// MSER-5 truncation point: the index (a multiple of 5) minimising the variance of the remaining mean,
/// searched over the first half of the series. 0 for short series.
size_t mserTruncation(const std::vector<double>& values);

}  // namespace furrow
