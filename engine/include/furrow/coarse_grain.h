// furrow — coarse-grained continuum fields (MODEL.md, "Measurements"), time-averaged over samples.
//
//   furrow::CoarseGrainSettings settings;          // grid, frame, kernel
//   settings.frame = furrow::CoarseGrainFrame::plow;
//   furrow::CoarseGrainer cg(settings);
//   world.setContactRecording(true);               // before the steps that are sampled
//   for (...) { world.step(100); cg.sample(world); }
//   furrow::CoarseGrainFields fields = cg.fields(); // or writeFieldsCsv(cg, path), writeFieldsVti(cg, path)
//
// Definitions (Goldhirsch 2010; Weinhart et al. 2012), in 2D, all per unit area, at the cell centres r:
//   density          rho(r)  = sum_i m_i W(r - x_i)                        (dynamic grains only)
//   packing fraction phi(r)  = sum_i pi a_i^2 W(r - x_i)                   (a_i the grain radius)
//   momentum         p(r)    = sum_i m_i v_i W(r - x_i),  velocity V = <p> / <rho> (mass-weighted mean)
//   kinetic stress   sk(r)   = sum_i m_i v'_i v'_i W(r - x_i),  v'_i = v_i - V(r) of the same sample.
//                    Computed exactly, with no second pass, as sum m v v W - p p / rho (the cross terms
//                    sum to -rho V V), sample by sample; so sk holds no temporal fluctuations of V.
//   contact stress   sc(r)   = sum_contacts f ⊗ b  int_0^1 W(r - c0 - s b) ds, f the force on the grain A.
//                    Grain–grain: b = x_A - x_B (nearest image), the segment joins the two centres.
//                    Plow disk, floor grain, flat wall: b = x_A - contact point, the segment from the
//                    contact point to the centre of A (the boundary carries the rest).
//                    The line integral uses 8-point Gauss–Legendre quadrature on s in [0, 1] (each node
//                    deposits a normalised kernel, so the domain integral of sc is exactly sum f ⊗ b).
//   stress           sigma = sk + sc, compression positive (a static pile has sigma_yy > 0);
//                    pressure P = ½ tr sigma. sigma_xy and sigma_yx differ by the contacts' couples.
//   power            collisional / frictional: each contact's P_c, P_f deposited at its contact point.
//   shear rate       gammaDot = sqrt(2 D':D'), D = sym grad V, D' = D - ½ tr(D) I (2D), with grad V from
//                    central differences of the time-averaged V on the grid (one-sided at the grid
//                    edges and next to empty cells; periodic in x if the grid spans the domain).
// The time average of every field except V and gammaDot is the mean over samples of the per-sample field.
//
// Kernels, normalised so that each integrates to 1 over the periodic domain (cutoff < L/2):
//   Gaussian: W = exp(-r^2 / 2w^2) / (2 pi w^2 (1 - e^{-9/2})) for r < 3w (renormalised after the cut).
//   Lucy:     W = 5 / (pi c^2) (1 + 3 r/c)(1 - r/c)^3 for r < c (c = 3.35 w has the Gaussian's variance).
//
// Frames: lab (x as in the state), or plow (x relative to the plow tip, velocities relative to the plow's
// velocity, both components). In both, x is periodic with the domain length L: the grid may cover a part
// of one period or exactly one period, never more.
//
// Contact powers: World::forEachContact reports them only if World::setContactRecording(true) was called
// before the step that is sampled (the flat wall's contacts are reported only then, too). Without it the
// power fields are zero and flat-wall contacts are missing from the stress.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "furrow/world.h"

namespace furrow {

/// Frame in which positions and velocities are coarse-grained.
enum class CoarseGrainFrame {
    lab,   ///< x as in the state, velocities in the lab
    plow,  ///< x - tip x (periodic with L), velocities minus the plow's velocity
};

/// Coarse-graining kernel (see the note above for the formulas).
enum class CoarseGrainKernel {
    gaussian,  ///< standard deviation width, cut at 3 width, renormalised
    lucy,      ///< Lucy polynomial of support radius width
};

/// The grid, frame and kernel. Cell (i, j) is centred at (originX + (i + ½) cellSize, originY + (j + ½) cellSize).
struct CoarseGrainSettings {
    double originX = 0.0;    ///< left edge of the grid, in the frame's x (unit: d)
    double originY = 0.0;    ///< bottom edge of the grid (unit: d)
    double cellSize = 0.5;   ///< cell side h (unit: d)
    int nx = 120;            ///< cells in x; nx cellSize must not exceed the domain length L
    int ny = 60;             ///< cells in y
    CoarseGrainFrame frame = CoarseGrainFrame::lab;
    CoarseGrainKernel kernel = CoarseGrainKernel::gaussian;
    double width = 1.0;      ///< Gaussian: standard deviation w (support 3w); Lucy: support radius c (unit: d)
};

/// Time-averaged fields at the cell centres; every array has nx * ny entries, index j * nx + i.
struct CoarseGrainFields {
    CoarseGrainSettings settings;
    std::int64_t samples = 0;               ///< number of samples averaged
    std::vector<double> packingFraction;    ///< phi (dimensionless)
    std::vector<double> density;            ///< rho, mass per unit area (unit: m̄ / d^2)
    std::vector<double> velocityX, velocityY;  ///< <p> / <rho> in the frame; 0 where rho = 0 (unit: sqrt(g d))
    std::vector<double> strainRateXX, strainRateXY, strainRateYY;  ///< D = sym grad V (unit: sqrt(g / d))
    std::vector<double> shearRate;          ///< gammaDot = sqrt(2 D':D') (unit: sqrt(g / d))
    std::vector<double> stressXX, stressXY, stressYX, stressYY;  ///< sigma, compression positive (unit: m̄ g / d)
    std::vector<double> kineticStressXX, kineticStressXY, kineticStressYY;  ///< the kinetic part sk (unit: m̄ g / d)
    std::vector<double> pressure;           ///< P = ½ (sigma_xx + sigma_yy) (unit: m̄ g / d)
    std::vector<double> collisionalPower;   ///< dissipated power per unit area, P_c (unit: m̄ g sqrt(g d) / d^2)
    std::vector<double> frictionalPower;    ///< dissipated power per unit area, P_f (unit: m̄ g sqrt(g d) / d^2)

    int nx() const { return settings.nx; }
    int ny() const { return settings.ny; }
    std::size_t index(int i, int j) const { return static_cast<std::size_t>(j) * static_cast<std::size_t>(settings.nx) + static_cast<std::size_t>(i); }
    /// x of the centre of cells in column i, in the frame (unit: d).
    double x(int i) const { return settings.originX + (i + 0.5) * settings.cellSize; }
    /// y of the centre of cells in row j (unit: d).
    double y(int j) const { return settings.originY + (j + 0.5) * settings.cellSize; }
};

/// Accumulates time averages of coarse-grained fields over samples. Buffers are allocated once in the
/// constructor; a sample allocates nothing (after the first ones, which size the contact and branch buffers).
/// Cost of a sample: O(grains + contacts) times the kernel footprint (2 cutoff / cellSize)^2 (a branch
/// costs 8 kernel terms per cell of its footprint), plus O(cells). Measured: 3000 grains, 5700 contacts,
/// Gaussian w = 1 on h = 0.5: ~18 ms, the time of ~180 steps; so sample every few hundred steps.
class CoarseGrainer {
public:
    /// Throws std::invalid_argument on a non-positive size, count or width.
    explicit CoarseGrainer(const CoarseGrainSettings& settings);

    /// Adds one sample: the world's state and the contacts of its last step (see the recording note above).
    void sample(const World& world);
    /// Adds one sample from a state and its contacts (as World::forEachContact reports them: bodyA a
    /// grain, bodyB a grain, a floor grain, a plow disk or -1 for the flat wall). domainLength is L
    /// (unit: d), polydispersity sets the grain masses (furrow::grainMass, a bed's;
    /// sample(world) uses the world's own Model::density, which also covers listed grains). Throws std::invalid_argument
    /// if the grid is wider than L or the kernel's cutoff is not below L / 2.
    void sample(const State& state, std::span<const ContactRecord> contacts, double domainLength, double polydispersity);

    /// Forgets all samples.
    void reset();

    /// The time-averaged fields of the samples so far (all zero if there are none).
    CoarseGrainFields fields() const;

    const CoarseGrainSettings& settings() const { return settings_; }
    std::int64_t sampleCount() const { return samples_; }
    /// Support radius of the kernel: 3 w (Gaussian) or c (Lucy) (unit: d).
    double cutoff() const { return cutoff_; }
    /// The kernel at distance r (unit: 1 / d^2); integrates to 1 over the plane.
    double kernel(double r) const;

private:
    /// sample() with the grains' areal density (Model::density, unit: m̄ / d^2) instead of a bed's p.
    void sampleWithDensity(const State& state, std::span<const ContactRecord> contacts, double domainLength, double density);
    struct Footprint {
        std::int32_t cell;
        double weight;
    };
    /// Fills footprint_ with the grid cells within the cutoff of (px, py) (frame coordinates) and W there.
    void gatherWeights(double px, double py);
    /// Appends the cells near (px, py) with scale W.
    void appendWeights(double px, double py, double scale);
    /// Fills footprint_ with the line integral of W along start + s branch, s in [0, 1] (8 Gauss–Legendre nodes).
    void gatherBranchWeights(double startX, double startY, double branchX, double branchY);
    double kernelOfSquare(double r2) const;

    CoarseGrainSettings settings_;
    double cutoff_ = 0, cutoff2_ = 0;
    double normalisation_ = 0, inverseTwoWidth2_ = 0, inverseWidth_ = 0;
    double length_ = 0;  ///< L of the current sample
    std::int64_t samples_ = 0;

    // Sums over samples, one value per cell.
    std::vector<double> sumPackingFraction_, sumDensity_, sumMomentumX_, sumMomentumY_;
    std::vector<double> sumKineticXX_, sumKineticXY_, sumKineticYY_;
    std::vector<double> sumContactXX_, sumContactXY_, sumContactYX_, sumContactYY_;
    std::vector<double> sumCollisional_, sumFrictional_;
    // Per-sample scratch for the kinetic stress (density, momentum, sum m v v W), reused.
    std::vector<double> density_, momentumX_, momentumY_, secondXX_, secondXY_, secondYY_;
    std::vector<Footprint> footprint_;
    std::vector<double> rowWeight_, columnWeight_;
    std::vector<double> branchRow_, branchColumn_;  ///< per row / column and node: distance², weight factor
    std::vector<ContactRecord> contacts_;
};

/// Fills the strain rate and shear rate of fields from their mean velocity: central differences,
/// one-sided next to an edge or an empty cell (zero density), periodic in x when the grid spans
/// exactly one period of domainLength (unit: d). CoarseGrainer::fields uses it.
void velocityGradient(CoarseGrainFields& fields, const CoarseGrainSettings& grid, double domainLength);

}  // namespace furrow
