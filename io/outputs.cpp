// furrow — run outputs: time-series columns, statistics, spectra, VTK snapshots, atomic writes.
#include "outputs.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <fcntl.h>
#include <unistd.h>

namespace furrow {

const std::vector<TimeseriesColumn>& timeseriesColumns() {
    static const std::vector<TimeseriesColumn> columns = {
        {"time", [](const Observables& o) { return o.time; }},
        {"step", [](const Observables& o) { return static_cast<double>(o.step); }},
        {"plow_tip_x", [](const Observables& o) { return o.plowTipX; }},
        {"plow_tip_y", [](const Observables& o) { return o.plowTipY; }},
        {"lift_force", [](const Observables& o) { return o.liftForce; }},
        {"drag_force", [](const Observables& o) { return o.dragForce; }},
        {"plowed_mass_geometric", [](const Observables& o) { return o.plowedMassGeometric; }},
        {"plowed_mass_area", [](const Observables& o) { return o.plowedMassArea; }},
        {"plowed_mass_momentum", [](const Observables& o) { return o.plowedMassMomentum; }},
        {"contact_length", [](const Observables& o) { return o.contactLength; }},
        {"avalanche_angle", [](const Observables& o) { return o.avalancheAngle; }},
        {"mound_toe_distance", [](const Observables& o) { return o.moundToeDistance; }},
        {"plowed_surface_height", [](const Observables& o) { return o.plowedSurfaceHeight; }},
        {"translational_kinetic", [](const Observables& o) { return o.translationalKinetic; }},
        {"rotational_kinetic", [](const Observables& o) { return o.rotationalKinetic; }},
        {"gravitational", [](const Observables& o) { return o.gravitational; }},
        {"elastic", [](const Observables& o) { return o.elastic; }},
        {"total_energy", [](const Observables& o) { return o.totalEnergy(); }},
        {"injected_power", [](const Observables& o) { return o.injectedPower; }},
        {"collisional_power", [](const Observables& o) { return o.collisionalPower; }},
        {"frictional_power", [](const Observables& o) { return o.frictionalPower; }},
        {"injected_work", [](const Observables& o) { return o.injectedWork; }},
        {"collisional_dissipation", [](const Observables& o) { return o.collisionalDissipation; }},
        {"frictional_dissipation", [](const Observables& o) { return o.frictionalDissipation; }},
        {"energy_residual", [](const Observables& o) { return o.energyResidual; }},
        {"contact_count", [](const Observables& o) { return static_cast<double>(o.contactCount); }},
        {"max_overlap_fraction", [](const Observables& o) { return o.maxOverlapFraction; }},
    };
    return columns;
}

std::string timeseriesHeader() {
    std::string header;
    for (const auto& c : timeseriesColumns()) {
        if (!header.empty()) header += ',';
        header.append(c.name);
    }
    return header;
}

std::string timeseriesRow(const Observables& o) {
    std::string row;
    char buffer[40];
    for (const auto& c : timeseriesColumns()) {
        std::snprintf(buffer, sizeof buffer, "%.17g", c.value(o));
        if (!row.empty()) row += ',';
        row += buffer;
    }
    return row;
}

void writeFileAtomic(const std::string& path, const std::string& content) {
    const std::string partial = path + ".partial";
    const int fd = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) throw std::runtime_error("cannot write " + partial + ": " + std::strerror(errno));
    size_t written = 0;
    while (written < content.size()) {
        const ssize_t n = ::write(fd, content.data() + written, content.size() - written);
        if (n < 0) {
            if (errno == EINTR) continue;
            const std::string reason = std::strerror(errno);
            ::close(fd);
            throw std::runtime_error("failed writing " + partial + ": " + reason);
        }
        written += static_cast<size_t>(n);
    }
    ::fsync(fd);
    ::close(fd);
    if (std::rename(partial.c_str(), path.c_str()) != 0)
        throw std::runtime_error("cannot rename " + partial + " to " + path + ": " + std::strerror(errno));
}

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
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int n = 0;
    for (size_t b = 0; b < count.size(); ++b) {
        if (count[b] == 0) continue;
        const double x = sumLogF[b] / count[b], y = sumLogP[b] / count[b];
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        ++n;
    }
    if (n < 3) return 0.0;
    const double denominator = n * sxx - sx * sx;
    return denominator != 0 ? (n * sxy - sx * sy) / denominator : 0.0;
}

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

std::vector<std::int32_t> contactCounts(const State& state, double length, bool flatWall) {
    // A cell grid over every body (cells of the largest diameter), pairs tested once each.
    const int bodies = state.bodyCount();
    std::vector<std::int32_t> counts(static_cast<size_t>(bodies), 0);
    if (bodies == 0) return counts;
    double maxRadius = 0, minY = 1e300, maxY = -1e300;
    for (int b = 0; b < bodies; ++b) {
        maxRadius = std::max(maxRadius, state.radius[b]);
        minY = std::min(minY, state.y[b]);
        maxY = std::max(maxY, state.y[b]);
    }
    const double cell = std::max(2 * maxRadius, 1e-3);
    const int columns = std::max(1, static_cast<int>(std::floor(length / cell)));
    const double cellX = length / columns;
    const int rows = std::max(1, static_cast<int>(std::floor((maxY - minY) / cell)) + 1);
    if (static_cast<double>(rows) * columns > 4e7) return counts;  // absurd extents: skip
    std::vector<std::vector<std::int32_t>> grid(static_cast<size_t>(rows) * columns);
    auto columnOf = [&](double x) {
        const double wrapped = x - length * std::floor(x / length);
        return std::min(columns - 1, static_cast<int>(wrapped / cellX));
    };
    auto rowOf = [&](double y) { return std::min(rows - 1, static_cast<int>((y - minY) / cell)); };
    for (int b = 0; b < bodies; ++b) grid[static_cast<size_t>(rowOf(state.y[b])) * columns + columnOf(state.x[b])].push_back(b);
    const int grains = state.grainCount;
    for (int a = 0; a < bodies; ++a) {
        const int r = rowOf(state.y[a]), c = columnOf(state.x[a]);
        for (int dr = -1; dr <= 1; ++dr) {
            if (r + dr < 0 || r + dr >= rows) continue;
            for (int dc = -1; dc <= 1; ++dc) {
                if (columns < 3 && dc != 0) continue;
                const int cc = (c + dc + columns) % columns;
                for (std::int32_t b : grid[static_cast<size_t>(r + dr) * columns + cc]) {
                    if (b <= a) continue;
                    if (a >= grains && b >= grains) continue;  // floor and plow bodies never touch each other
                    double dx = state.x[a] - state.x[b];
                    dx -= length * std::nearbyint(dx / length);
                    const double dy = state.y[a] - state.y[b];
                    const double reach = state.radius[a] + state.radius[b];
                    if (dx * dx + dy * dy < reach * reach) {
                        ++counts[a];
                        ++counts[b];
                    }
                }
            }
        }
    }
    if (flatWall)
        for (int i = 0; i < grains; ++i)
            if (state.y[i] < state.radius[i]) ++counts[i];
    return counts;
}

std::string vtpText(const State& state, double length, bool flatWall) {
    const int bodies = state.bodyCount();
    const auto counts = contactCounts(state, length, flatWall);
    // Grains in id order, then floor grains, then plow disks.
    std::vector<int> order(static_cast<size_t>(bodies));
    for (int i = 0; i < state.grainCount; ++i) {
        const int id = state.grainId[i];
        order[(id >= 0 && id < state.grainCount) ? id : i] = i;
    }
    for (int b = state.grainCount; b < bodies; ++b) order[b] = b;
    std::ostringstream out;
    out.precision(9);
    out << "<?xml version=\"1.0\"?>\n"
        << "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
        << "  <PolyData>\n"
        << "    <Piece NumberOfPoints=\"" << bodies << "\" NumberOfVerts=\"" << bodies
        << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
        << "      <FieldData>\n"
        << "        <DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" format=\"ascii\">" << state.time
        << "</DataArray>\n"
        << "      </FieldData>\n"
        << "      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n";
    auto scalarArray = [&](const char* name, const char* type, auto value) {
        out << "        <DataArray type=\"" << type << "\" Name=\"" << name << "\" format=\"ascii\">\n";
        for (int k = 0; k < bodies; ++k) out << (k % 8 == 0 ? "          " : " ") << value(order[k]) << (k % 8 == 7 ? "\n" : "");
        out << "\n        </DataArray>\n";
    };
    scalarArray("radius", "Float64", [&](int b) { return state.radius[b]; });
    out << "        <DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n";
    for (int k = 0; k < bodies; ++k) out << "          " << state.vx[order[k]] << " " << state.vy[order[k]] << " 0\n";
    out << "        </DataArray>\n";
    scalarArray("spin", "Float64", [&](int b) { return state.spin[b]; });
    scalarArray("contact_count", "Int32", [&](int b) { return counts[b]; });
    scalarArray("id", "Int32", [&](int b) { return b < state.grainCount ? state.grainId[b] : -1; });
    scalarArray("kind", "Int32", [&](int b) { return b < state.grainCount ? 0 : b < state.firstPlowDisk() ? 1 : 2; });
    out << "      </PointData>\n"
        << "      <Points>\n"
        << "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">\n";
    for (int k = 0; k < bodies; ++k) {
        const int b = order[k];
        const double x = state.x[b] - length * std::floor(state.x[b] / length);
        out << "          " << x << " " << state.y[b] << " 0\n";
    }
    out << "        </DataArray>\n"
        << "      </Points>\n"
        << "      <Verts>\n"
        << "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
    for (int k = 0; k < bodies; ++k) out << (k % 16 == 0 ? "          " : " ") << k << (k % 16 == 15 ? "\n" : "");
    out << "\n        </DataArray>\n"
        << "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
    for (int k = 0; k < bodies; ++k) out << (k % 16 == 0 ? "          " : " ") << k + 1 << (k % 16 == 15 ? "\n" : "");
    out << "\n        </DataArray>\n"
        << "      </Verts>\n"
        << "    </Piece>\n"
        << "  </PolyData>\n"
        << "</VTKFile>\n";
    return out.str();
}

}  // namespace furrow
