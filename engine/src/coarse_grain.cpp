// furrow — coarse-graining: kernel deposits of grain and contact quantities on a grid (see coarse_grain.h).
#include "furrow/coarse_grain.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "furrow/contact_law.h"

namespace furrow {

namespace {

constexpr int kBranchNodes = 8;

/// 8-point Gauss–Legendre rule mapped to s in [0, 1] (nodes and weights; the weights sum to 1).
/// Exact for polynomials of degree 15 in s; the kernel along a branch of length ~d with w ~ d is smooth.
struct BranchQuadrature {
    std::array<double, kBranchNodes> node{}, weight{};
    BranchQuadrature() {
        constexpr std::array<double, 4> t = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                             0.9602898564975363};
        constexpr std::array<double, 4> w = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                             0.1012285362903763};
        for (int k = 0; k < 4; ++k) {
            node[2 * k] = 0.5 * (1.0 - t[k]);
            node[2 * k + 1] = 0.5 * (1.0 + t[k]);
            weight[2 * k] = weight[2 * k + 1] = 0.5 * w[k];
        }
    }
};

const BranchQuadrature kBranch;

/// Gaussian cut at this many widths.
constexpr double kGaussianCut = 3.0;

}  // namespace

CoarseGrainer::CoarseGrainer(const CoarseGrainSettings& settings) : settings_(settings) {
    const auto& s = settings_;
    if (!(s.cellSize > 0) || s.nx <= 0 || s.ny <= 0 || !(s.width > 0) || !std::isfinite(s.originX) ||
        !std::isfinite(s.originY)) {
        std::ostringstream message;
        message << "coarse-graining grid: cell_size = " << s.cellSize << ", nx = " << s.nx << ", ny = " << s.ny
                << ", width = " << s.width << ": sizes, counts and the kernel width must be positive";
        throw std::invalid_argument(message.str());
    }
    if (s.kernel == CoarseGrainKernel::gaussian) {
        // Renormalised after the cut: the 2D Gaussian holds 1 - exp(-9/2) of its mass within 3w.
        cutoff_ = kGaussianCut * s.width;
        inverseTwoWidth2_ = 1.0 / (2.0 * s.width * s.width);
        normalisation_ = 1.0 / (2.0 * std::numbers::pi * s.width * s.width *
                                (1.0 - std::exp(-0.5 * kGaussianCut * kGaussianCut)));
    } else {
        cutoff_ = s.width;
        inverseWidth_ = 1.0 / s.width;
        normalisation_ = 5.0 / (std::numbers::pi * s.width * s.width);
    }
    cutoff2_ = cutoff_ * cutoff_;

    const auto cells = static_cast<size_t>(s.nx) * static_cast<size_t>(s.ny);
    for (auto* v : {&sumPackingFraction_, &sumDensity_, &sumMomentumX_, &sumMomentumY_, &sumKineticXX_,
                    &sumKineticXY_, &sumKineticYY_, &sumContactXX_, &sumContactXY_, &sumContactYX_,
                    &sumContactYY_, &sumCollisional_, &sumFrictional_, &density_, &momentumX_, &momentumY_,
                    &secondXX_, &secondXY_, &secondYY_})
        v->assign(cells, 0.0);
    // The footprint of one deposit: at most (2 cutoff / h + 1)^2 cells (three images in x share it).
    const auto span = static_cast<size_t>(2.0 * cutoff_ / s.cellSize) + 2;
    footprint_.reserve(span * span);
    rowWeight_.resize(span);
    columnWeight_.resize(span);
}

void CoarseGrainer::reset() {
    samples_ = 0;
    for (auto* v : {&sumPackingFraction_, &sumDensity_, &sumMomentumX_, &sumMomentumY_, &sumKineticXX_,
                    &sumKineticXY_, &sumKineticYY_, &sumContactXX_, &sumContactXY_, &sumContactYX_,
                    &sumContactYY_, &sumCollisional_, &sumFrictional_})
        std::fill(v->begin(), v->end(), 0.0);
}

double CoarseGrainer::kernelOfSquare(double r2) const {
    if (r2 >= cutoff2_) return 0.0;
    if (settings_.kernel == CoarseGrainKernel::gaussian) return normalisation_ * std::exp(-r2 * inverseTwoWidth2_);
    const double q = std::sqrt(r2) * inverseWidth_, u = 1.0 - q;
    return normalisation_ * (1.0 + 3.0 * q) * u * u * u;
}

double CoarseGrainer::kernel(double r) const { return kernelOfSquare(r * r); }

namespace {

/// First and last index of the cells whose centre origin + (k + ½) h lies in [low, high] (relative to
/// the origin), clipped to [0, count). Clamped as doubles first, so a far-away point cannot overflow.
int firstCell(double low, double invH, int count) {
    return static_cast<int>(std::clamp(std::ceil(low * invH - 0.5), 0.0, static_cast<double>(count)));
}
int lastCell(double high, double invH, int count) {
    return static_cast<int>(std::clamp(std::floor(high * invH - 0.5), -1.0, static_cast<double>(count - 1)));
}

}  // namespace

void CoarseGrainer::gatherWeights(double px, double py) {
    footprint_.clear();
    appendWeights(px, py, 1.0);
}

void CoarseGrainer::appendWeights(double px, double py, double scale) {
    const auto& s = settings_;
    const double h = s.cellSize, invH = 1.0 / h;
    const int j0 = firstCell(py - cutoff_ - s.originY, invH, s.ny), j1 = lastCell(py + cutoff_ - s.originY, invH, s.ny);
    if (j0 > j1) return;
    // x is periodic: wrap px into [originX, originX + L); the grid spans at most L and the cutoff is below
    // L / 2, so each cell sees at most one of the images px - L, px, px + L. Most points of a sample lie
    // outside a grid around the plow: their columns are looked at before any weight is formed.
    const double base = px - length_ * std::floor((px - s.originX) / length_);
    std::array<int, 3> firstColumn{}, lastColumn{};
    bool anyColumn = false;
    for (int image = -1; image <= 1; ++image) {
        const double qx = base + image * length_;
        firstColumn[static_cast<size_t>(image + 1)] = firstCell(qx - cutoff_ - s.originX, invH, s.nx);
        lastColumn[static_cast<size_t>(image + 1)] = lastCell(qx + cutoff_ - s.originX, invH, s.nx);
        anyColumn = anyColumn || firstColumn[static_cast<size_t>(image + 1)] <= lastColumn[static_cast<size_t>(image + 1)];
    }
    if (!anyColumn) return;
    const bool gaussian = s.kernel == CoarseGrainKernel::gaussian;
    if (gaussian)
        for (int j = j0; j <= j1; ++j) {
            const double dy = s.originY + (j + 0.5) * h - py;
            rowWeight_[static_cast<size_t>(j - j0)] = std::exp(-dy * dy * inverseTwoWidth2_);
        }
    const double amplitude = scale * normalisation_;
    for (int image = -1; image <= 1; ++image) {
        const double qx = base + image * length_;
        const int i0 = firstColumn[static_cast<size_t>(image + 1)];
        const int i1 = lastColumn[static_cast<size_t>(image + 1)];
        if (i0 > i1) continue;
        if (gaussian)
            for (int i = i0; i <= i1; ++i) {
                const double dx = s.originX + (i + 0.5) * h - qx;
                columnWeight_[static_cast<size_t>(i - i0)] = std::exp(-dx * dx * inverseTwoWidth2_);
            }
        for (int j = j0; j <= j1; ++j) {
            const double dy = s.originY + (j + 0.5) * h - py;
            const double ey = gaussian ? rowWeight_[static_cast<size_t>(j - j0)] : 0.0;
            const std::int32_t row = j * s.nx;
            for (int i = i0; i <= i1; ++i) {
                const double dx = s.originX + (i + 0.5) * h - qx;
                const double r2 = dx * dx + dy * dy;
                if (r2 >= cutoff2_) continue;
                // Gaussian: separable, W = A exp(-dx²/2w²) exp(-dy²/2w²); Lucy needs r itself.
                const double weight = gaussian ? amplitude * ey * columnWeight_[static_cast<size_t>(i - i0)]
                                               : scale * kernelOfSquare(r2);
                footprint_.push_back({row + i, weight});
            }
        }
    }
}

void CoarseGrainer::gatherBranchWeights(double startX, double startY, double branchX, double branchY) {
    // The line integral int_0^1 W(r - start - s branch) ds at every cell, by the 8-node rule, in one pass
    // over the union of the nodes' footprints (one entry per cell, not one per node and cell).
    constexpr int nodes = kBranchNodes;
    footprint_.clear();
    const auto& s = settings_;
    const double h = s.cellSize, invH = 1.0 / h;
    // Shift the whole segment by the start point's periodic wrap, so its nodes stay together.
    const double shift = -length_ * std::floor((startX - s.originX) / length_);
    std::array<double, nodes> nodeX{}, nodeY{};
    double minX = 1e300, maxX = -1e300, minY = 1e300, maxY = -1e300;
    for (int q = 0; q < nodes; ++q) {
        nodeX[q] = startX + shift + kBranch.node[q] * branchX;
        nodeY[q] = startY + kBranch.node[q] * branchY;
        minX = std::min(minX, nodeX[q]);
        maxX = std::max(maxX, nodeX[q]);
        minY = std::min(minY, nodeY[q]);
        maxY = std::max(maxY, nodeY[q]);
    }
    if (maxX - minX + 2 * cutoff_ >= length_) {
        // A branch too long for the image logic below (never for contacting grains): node by node.
        for (int q = 0; q < nodes; ++q) appendWeights(nodeX[q], nodeY[q], kBranch.weight[q]);
        return;
    }
    const int j0 = firstCell(minY - cutoff_ - s.originY, invH, s.ny);
    const int j1 = lastCell(maxY + cutoff_ - s.originY, invH, s.ny);
    if (j0 > j1) return;
    // The images' columns first: a branch outside the grid costs no weight.
    std::array<int, 3> firstColumn{}, lastColumn{};
    bool anyColumn = false;
    for (int image = -1; image <= 1; ++image) {
        const double offset = image * length_;
        firstColumn[static_cast<size_t>(image + 1)] = firstCell(minX + offset - cutoff_ - s.originX, invH, s.nx);
        lastColumn[static_cast<size_t>(image + 1)] = lastCell(maxX + offset + cutoff_ - s.originX, invH, s.nx);
        anyColumn = anyColumn || firstColumn[static_cast<size_t>(image + 1)] <= lastColumn[static_cast<size_t>(image + 1)];
    }
    if (!anyColumn) return;
    const bool gaussian = s.kernel == CoarseGrainKernel::gaussian;
    const auto rows = static_cast<size_t>(j1 - j0 + 1);
    if (branchRow_.size() < 2 * nodes * rows) branchRow_.resize(2 * nodes * rows);
    // Per row and node: dy^2 and (Gaussian) the node's quadrature weight times exp(-dy^2 / 2w^2).
    for (int j = j0; j <= j1; ++j) {
        double* row = branchRow_.data() + 2 * nodes * static_cast<size_t>(j - j0);
        const double y = s.originY + (j + 0.5) * h;
        for (int q = 0; q < nodes; ++q) {
            const double dy = y - nodeY[q];
            row[q] = dy * dy;
            row[nodes + q] = gaussian ? kBranch.weight[q] * std::exp(-dy * dy * inverseTwoWidth2_) : kBranch.weight[q];
        }
    }
    for (int image = -1; image <= 1; ++image) {
        const double offset = image * length_;
        const int i0 = firstColumn[static_cast<size_t>(image + 1)];
        const int i1 = lastColumn[static_cast<size_t>(image + 1)];
        if (i0 > i1) continue;
        const auto columns = static_cast<size_t>(i1 - i0 + 1);
        if (branchColumn_.size() < 2 * nodes * columns) branchColumn_.resize(2 * nodes * columns);
        for (int i = i0; i <= i1; ++i) {
            double* column = branchColumn_.data() + 2 * nodes * static_cast<size_t>(i - i0);
            const double x = s.originX + (i + 0.5) * h;
            for (int q = 0; q < nodes; ++q) {
                const double dx = x - (nodeX[q] + offset);
                column[q] = dx * dx;
                column[nodes + q] = gaussian ? std::exp(-dx * dx * inverseTwoWidth2_) : 1.0;
            }
        }
        for (int j = j0; j <= j1; ++j) {
            const double* row = branchRow_.data() + 2 * nodes * static_cast<size_t>(j - j0);
            const std::int32_t rowStart = j * s.nx;
            for (int i = i0; i <= i1; ++i) {
                const double* column = branchColumn_.data() + 2 * nodes * static_cast<size_t>(i - i0);
                double sum = 0;
                if (gaussian) {
                    for (int q = 0; q < nodes; ++q) {
                        const double r2 = row[q] + column[q];
                        sum += r2 < cutoff2_ ? row[nodes + q] * column[nodes + q] : 0.0;
                    }
                } else {
                    for (int q = 0; q < nodes; ++q) {
                        // Lucy, branch-free: u = 0 beyond the support.
                        const double r = std::sqrt(row[q] + column[q]) * inverseWidth_;
                        const double u = std::max(0.0, 1.0 - r);
                        sum += row[nodes + q] * (1.0 + 3.0 * r) * u * u * u;
                    }
                }
                if (sum != 0.0) footprint_.push_back({rowStart + i, normalisation_ * sum});
            }
        }
    }
}

void CoarseGrainer::sample(const World& world) {
    contacts_.clear();
    world.forEachContact([this](const ContactRecord& c) { contacts_.push_back(c); });
    // The world's own density (grainDensity): listed grains weigh m̄ on average, as in the step.
    sampleWithDensity(world.state(), contacts_, world.model().scene.domain.length, world.model().density);
}

void CoarseGrainer::sample(const State& state, std::span<const ContactRecord> contacts, double domainLength,
                           double polydispersity) {
    sampleWithDensity(state, contacts, domainLength, materialDensity(polydispersity));
}

void CoarseGrainer::sampleWithDensity(const State& state, std::span<const ContactRecord> contacts, double domainLength,
                                      double density) {
    const auto& s = settings_;
    if (!(domainLength > 0) || s.nx * s.cellSize > domainLength * (1.0 + 1e-12) || !(cutoff_ < 0.5 * domainLength)) {
        std::ostringstream message;
        message << "coarse-graining grid: nx * cell_size = " << s.nx * s.cellSize << " and kernel cutoff " << cutoff_
                << " for a periodic length L = " << domainLength
                << ": the grid must not be wider than L and the cutoff must be below L / 2";
        throw std::invalid_argument(message.str());
    }
    length_ = domainLength;
    const bool plowFrame = s.frame == CoarseGrainFrame::plow;
    const double frameX = plowFrame ? state.plow.tipX : 0.0;
    const double frameVx = plowFrame ? state.plow.velocityX : 0.0;
    const double frameVy = plowFrame ? state.plow.velocityY : 0.0;

    // Grains: packing fraction (linear, summed directly) and this sample's density, momentum and
    // second moment sum m v v W, from which the kinetic stress follows per cell.
    for (std::int32_t i = 0; i < state.grainCount; ++i) {
        const double r = state.radius[i];
        const double m = diskMass(density, r), area = std::numbers::pi * r * r;
        const double vx = state.vx[i] - frameVx, vy = state.vy[i] - frameVy;
        gatherWeights(state.x[i] - frameX, state.y[i]);
        for (const auto& f : footprint_) {
            const auto c = static_cast<size_t>(f.cell);
            const double mw = m * f.weight;
            sumPackingFraction_[c] += area * f.weight;
            density_[c] += mw;
            momentumX_[c] += mw * vx;
            momentumY_[c] += mw * vy;
            secondXX_[c] += mw * vx * vx;
            secondXY_[c] += mw * vx * vy;
            secondYY_[c] += mw * vy * vy;
        }
    }
    // Kinetic stress with v' relative to this sample's CG velocity: sum m v' v' W = sum m v v W - p p / rho.
    for (size_t c = 0; c < density_.size(); ++c) {
        const double rho = density_[c];
        if (rho > 0) {
            const double px = momentumX_[c], py = momentumY_[c];
            sumDensity_[c] += rho;
            sumMomentumX_[c] += px;
            sumMomentumY_[c] += py;
            sumKineticXX_[c] += secondXX_[c] - px * px / rho;
            sumKineticXY_[c] += secondXY_[c] - px * py / rho;
            sumKineticYY_[c] += secondYY_[c] - py * py / rho;
        }
        density_[c] = momentumX_[c] = momentumY_[c] = secondXX_[c] = secondXY_[c] = secondYY_[c] = 0.0;
    }

    // Contacts: stress along the branch (8 Gauss–Legendre nodes), powers at the contact point.
    const double invLength = 1.0 / domainLength;
    for (const auto& contact : contacts) {
        const std::int32_t a = contact.bodyA, b = contact.bodyB;
        const double xa = state.x[static_cast<size_t>(a)] - frameX, ya = state.y[static_cast<size_t>(a)];
        double branchX, branchY;
        if (b >= 0 && b < state.grainCount) {
            // Grain–grain: from the centre of B (nearest image) to the centre of A.
            branchX = state.x[static_cast<size_t>(a)] - state.x[static_cast<size_t>(b)];
            branchX -= domainLength * std::nearbyint(branchX * invLength);
            branchY = ya - state.y[static_cast<size_t>(b)];
        } else {
            // Floor grain, plow disk or flat wall: from the contact point to the centre of A.
            branchX = state.x[static_cast<size_t>(a)] - contact.contactX;
            branchY = ya - contact.contactY;
        }
        const double startX = xa - branchX, startY = ya - branchY;
        const double sxx = contact.forceX * branchX, sxy = contact.forceX * branchY;
        const double syx = contact.forceY * branchX, syy = contact.forceY * branchY;
        gatherBranchWeights(startX, startY, branchX, branchY);
        for (const auto& f : footprint_) {
            const auto c = static_cast<size_t>(f.cell);
            sumContactXX_[c] += f.weight * sxx;
            sumContactXY_[c] += f.weight * sxy;
            sumContactYX_[c] += f.weight * syx;
            sumContactYY_[c] += f.weight * syy;
        }
        if (contact.collisionalPower != 0.0 || contact.frictionalPower != 0.0) {
            gatherWeights(contact.contactX - frameX, contact.contactY);
            for (const auto& f : footprint_) {
                const auto c = static_cast<size_t>(f.cell);
                sumCollisional_[c] += f.weight * contact.collisionalPower;
                sumFrictional_[c] += f.weight * contact.frictionalPower;
            }
        }
    }
    ++samples_;
}

CoarseGrainFields CoarseGrainer::fields() const {
    const auto& s = settings_;
    CoarseGrainFields out;
    out.settings = s;
    out.samples = samples_;
    const size_t cells = sumDensity_.size();
    for (auto* v : {&out.packingFraction, &out.density, &out.velocityX, &out.velocityY, &out.strainRateXX,
                    &out.strainRateXY, &out.strainRateYY, &out.shearRate, &out.stressXX, &out.stressXY, &out.stressYX,
                    &out.stressYY, &out.kineticStressXX, &out.kineticStressXY, &out.kineticStressYY, &out.pressure,
                    &out.collisionalPower, &out.frictionalPower})
        v->assign(cells, 0.0);
    if (samples_ == 0) return out;
    const double invSamples = 1.0 / static_cast<double>(samples_);

    // Means over samples; the velocity is mass weighted, <p> / <rho>.
    for (size_t c = 0; c < cells; ++c) {
        out.packingFraction[c] = sumPackingFraction_[c] * invSamples;
        out.density[c] = sumDensity_[c] * invSamples;
        if (sumDensity_[c] > 0) {
            out.velocityX[c] = sumMomentumX_[c] / sumDensity_[c];
            out.velocityY[c] = sumMomentumY_[c] / sumDensity_[c];
        }
        out.kineticStressXX[c] = sumKineticXX_[c] * invSamples;
        out.kineticStressXY[c] = sumKineticXY_[c] * invSamples;
        out.kineticStressYY[c] = sumKineticYY_[c] * invSamples;
        out.stressXX[c] = out.kineticStressXX[c] + sumContactXX_[c] * invSamples;
        out.stressXY[c] = out.kineticStressXY[c] + sumContactXY_[c] * invSamples;
        out.stressYX[c] = out.kineticStressXY[c] + sumContactYX_[c] * invSamples;
        out.stressYY[c] = out.kineticStressYY[c] + sumContactYY_[c] * invSamples;
        out.pressure[c] = 0.5 * (out.stressXX[c] + out.stressYY[c]);
        out.collisionalPower[c] = sumCollisional_[c] * invSamples;
        out.frictionalPower[c] = sumFrictional_[c] * invSamples;
    }

    velocityGradient(out, s, length_);
    return out;
}

void velocityGradient(CoarseGrainFields& out, const CoarseGrainSettings& s, double domainLength) {
    // Velocity gradient by central differences of the mean velocity; one-sided next to an edge or an
    // empty cell (no grain within the cutoff in any sample), zero if both neighbours are missing.
    // Periodic in x when the grid spans exactly one period.
    const int nx = s.nx, ny = s.ny;
    const double h = s.cellSize;
    const bool periodicX = domainLength > 0 && std::fabs(nx * h - domainLength) <= 1e-9 * domainLength;
    auto defined = [&](int i, int j) { return out.density[out.index(i, j)] > 0; };
    // d/dx or d/dy of both velocity components at (i, j) from neighbours (iLow, jLow), (iHigh, jHigh).
    auto derivative = [&](int i, int j, int iLow, int jLow, bool hasLow, int iHigh, int jHigh, bool hasHigh,
                          double& dvx, double& dvy) {
        hasLow = hasLow && defined(iLow, jLow);
        hasHigh = hasHigh && defined(iHigh, jHigh);
        dvx = dvy = 0.0;
        if (!hasLow && !hasHigh) return;
        const size_t low = hasLow ? out.index(iLow, jLow) : out.index(i, j);
        const size_t high = hasHigh ? out.index(iHigh, jHigh) : out.index(i, j);
        const double span = (hasLow && hasHigh ? 2.0 : 1.0) * h;
        dvx = (out.velocityX[high] - out.velocityX[low]) / span;
        dvy = (out.velocityY[high] - out.velocityY[low]) / span;
    };
    for (int j = 0; j < ny; ++j) {
        for (int i = 0; i < nx; ++i) {
            if (!defined(i, j)) continue;
            const size_t c = out.index(i, j);
            int left = i - 1, right = i + 1;
            bool hasLeft = left >= 0, hasRight = right < nx;
            if (periodicX) {
                left = (left + nx) % nx;
                right = right % nx;
                hasLeft = hasRight = nx > 1;
            }
            double dvxdx, dvydx, dvxdy, dvydy;
            derivative(i, j, left, j, hasLeft, right, j, hasRight, dvxdx, dvydx);
            derivative(i, j, i, j - 1, j > 0, i, j + 1, j + 1 < ny, dvxdy, dvydy);
            out.strainRateXX[c] = dvxdx;
            out.strainRateYY[c] = dvydy;
            out.strainRateXY[c] = 0.5 * (dvxdy + dvydx);
            // 2D: D' = D - ½ tr(D) I, so 2 D':D' = (D_xx - D_yy)^2 + 4 D_xy^2.
            const double normalDifference = dvxdx - dvydy;
            out.shearRate[c] = std::sqrt(normalDifference * normalDifference +
                                         4.0 * out.strainRateXY[c] * out.strainRateXY[c]);
        }
    }
}

}  // namespace furrow
