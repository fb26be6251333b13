// furrow analysis — block averages and MSER-5 (see statistics.h).
#include "furrow/analysis/statistics.h"

#include <algorithm>
#include <cmath>

namespace furrow {

BlockAverage blockAverage(const std::vector<double>& values, int blocks) {
    BlockAverage result;
    result.samples = static_cast<std::int64_t>(values.size());
    if (values.empty()) return result;
    double sum = 0;
    for (double v : values) sum += v;
    result.mean = sum / static_cast<double>(values.size());
    blocks = std::min<int>(blocks, static_cast<int>(values.size()));
    if (blocks < 2) return result;
    const size_t size = values.size() / static_cast<size_t>(blocks);
    std::vector<double> means(static_cast<size_t>(blocks), 0.0);
    for (int b = 0; b < blocks; ++b) {
        for (size_t i = 0; i < size; ++i) means[b] += values[b * size + i];
        means[b] /= static_cast<double>(size);
    }
    double grand = 0;
    for (double m : means) grand += m;
    grand /= blocks;
    double variance = 0;
    for (double m : means) variance += (m - grand) * (m - grand);
    variance /= blocks - 1;
    result.error = std::sqrt(variance / blocks);
    result.blocks = blocks;
    return result;
}

RatioOfMeans ratioOfMeans(const std::vector<double>& numerator, const std::vector<double>& denominator, int blocks) {
    RatioOfMeans ratio;
    const std::size_t n = std::min(numerator.size(), denominator.size());
    if (n == 0) return ratio;
    double sumA = 0, sumB = 0;
    for (std::size_t i = 0; i < n; ++i) sumA += numerator[i], sumB += denominator[i];
    const double meanA = sumA / static_cast<double>(n), meanB = sumB / static_cast<double>(n);
    if (meanB == 0) return ratio;
    ratio.value = meanA / meanB;
    ratio.valid = std::isfinite(ratio.value);
    blocks = std::min<int>(blocks, static_cast<int>(n));
    if (blocks < 2) return ratio;
    const std::size_t size = n / static_cast<std::size_t>(blocks);
    std::vector<double> a(static_cast<std::size_t>(blocks), 0.0), b(static_cast<std::size_t>(blocks), 0.0);
    for (std::size_t k = 0; k < a.size(); ++k) {
        for (std::size_t i = k * size; i < (k + 1) * size; ++i) a[k] += numerator[i], b[k] += denominator[i];
        a[k] /= static_cast<double>(size), b[k] /= static_cast<double>(size);
    }
    double aBar = 0, bBar = 0;
    for (std::size_t k = 0; k < a.size(); ++k) aBar += a[k] / blocks, bBar += b[k] / blocks;
    double va = 0, vb = 0, c = 0;
    for (std::size_t k = 0; k < a.size(); ++k)
        va += (a[k] - aBar) * (a[k] - aBar), vb += (b[k] - bBar) * (b[k] - bBar), c += (a[k] - aBar) * (b[k] - bBar);
    // Variances of the grand means: the spread of the block means / (blocks - 1) / blocks.
    const double scale = 1.0 / ((blocks - 1.0) * blocks);
    va *= scale, vb *= scale, c *= scale;
    const double r = ratio.value;
    ratio.error = std::sqrt(std::max(0.0, (va - 2 * r * c + r * r * vb) / (meanB * meanB)));
    ratio.blocks = blocks;
    return ratio;
}

size_t mserTruncation(const std::vector<double>& values) {
    // MSER-5 (White 1997): batch means of 5, choose d minimising sum_{i>=d}(x_i - mean_d)² / (n - d)².
    const size_t batches = values.size() / 5;
    if (batches < 10) return 0;
    std::vector<double> means(batches, 0.0);
    for (size_t b = 0; b < batches; ++b) {
        for (size_t i = 0; i < 5; ++i) means[b] += values[5 * b + i];
        means[b] /= 5.0;
    }
    // Suffix sums give each candidate's variance in O(1).
    double sum = 0, sumSquares = 0, best = 1e300;
    size_t bestStart = 0;
    std::vector<double> statistic(batches, 0.0);
    for (size_t d = batches; d-- > 0;) {
        sum += means[d];
        sumSquares += means[d] * means[d];
        const double n = static_cast<double>(batches - d);
        statistic[d] = std::max(0.0, sumSquares - sum * sum / n) / (n * n);
    }
    for (size_t d = 0; d <= batches / 2; ++d)
        if (statistic[d] < best) {
            best = statistic[d];
            bestStart = d;
        }
    return 5 * bestStart;
}

}  // namespace furrow
