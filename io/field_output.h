// furrow — coarse-grained fields as files: CSV (one row per cell) and VTK ImageData XML (.vti, binary: appended raw arrays, io/vtk_xml.h).
// Their columns are the field table's (furrow/field_table.h), in its order.
//
//   writeFieldsCsv(cg, "fields.csv");   // x,y,phi,vx,vy,shear_rate,pressure,sigma_xx,sigma_xy,sigma_yy,
//                                       // collisional_power,frictional_power,samples
//   writeFieldsVti(cg, "fields.vti");   // every written field (density too) as cell data, and the
//                                       // velocity as a vector, for ParaView
//
// Rows and cells run with x fastest (cell (i, j) is row j * nx + i), at the cell centres. sigma_xy is the
// symmetric part ½ (sigma_xy + sigma_yx). Numbers are written with 17 significant digits, so they read
// back exactly (the .vti holds the doubles themselves). Files are written to NAME.partial and renamed, so a crash never leaves a complete-looking
// bad file. Units as in CoarseGrainFields (MODEL.md units: d, m̄, sqrt(d / g)).
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "furrow/coarse_grain.h"

namespace furrow {

/// A field file that cannot be written, with the path and the reason.
class FieldFileError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Writes the fields as CSV with a header line; throws FieldFileError if the file cannot be written.
void writeFieldsCsv(const CoarseGrainFields& fields, const std::string& path);
/// Writes the current time averages of cg as CSV.
void writeFieldsCsv(const CoarseGrainer& cg, const std::string& path);

/// Writes the fields as a VTK ImageData XML file (ASCII) with nx x ny cells, the field table's written
/// fields as CellData (phi, density, vx, vy, shear_rate, pressure, sigma_xx, sigma_xy, sigma_yy,
/// collisional_power, frictional_power), then velocity (3 components), and samples as FieldData.
void writeFieldsVti(const CoarseGrainFields& fields, const std::string& path);
/// Writes the current time averages of cg as .vti.
void writeFieldsVti(const CoarseGrainer& cg, const std::string& path);

/// Time averages of several parts (CoarseGrainer::fields() of disjoint sets of samples on one grid)
/// combined as if one CoarseGrainer had taken all their samples: every mean weighted by the parts'
/// sample counts, the velocity mass-weighted (<p> / <rho> from each part's rho V), and the strain rates
/// and shear rate recomputed from the combined velocity as CoarseGrainer::fields() does (central
/// differences, one-sided at edges and empty cells, periodic in x if the grid spans domainLength).
/// Equal to a single accumulator to rounding (not bit for bit). Throws FieldFileError if the grids differ.
CoarseGrainFields combineFields(const std::vector<CoarseGrainFields>& parts, double domainLength);

/// A block of consecutive field samples (for run checkpoints and steady-state selection).
struct FieldBlock {
    double firstTime = 0;       ///< time of the block's first sample (unit: sqrt(d / g))
    double lastTime = 0;        ///< time of its last sample
    CoarseGrainFields fields;   ///< the block's time averages
};

/// Field blocks as a small binary file (little-endian doubles, a magic, the grid, the step of the run's
/// checkpoint they belong to and the samples per block), and back. Reading checks the magic, the sizes
/// and the grid; throws FieldFileError.
std::string fieldBlocksBytes(const CoarseGrainSettings& grid, std::int64_t step, std::int64_t samplesPerBlock,
                             const std::vector<FieldBlock>& blocks);
struct FieldBlockFile {
    CoarseGrainSettings grid;
    std::int64_t step = 0;
    std::int64_t samplesPerBlock = 0;
    std::vector<FieldBlock> blocks;
};
FieldBlockFile parseFieldBlocks(const std::string& bytes, const std::string& path);

}  // namespace furrow
