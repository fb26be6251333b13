// furrow — coarse-grained fields as files: CSV (one row per cell) and VTK ImageData XML (.vti, ASCII).
//
//   writeFieldsCsv(cg, "fields.csv");   // x,y,phi,vx,vy,shear_rate,pressure,sigma_xx,sigma_xy,sigma_yy,
//                                       // collisional_power,frictional_power,samples
//   writeFieldsVti(cg, "fields.vti");   // the same arrays as cell data, for ParaView
//
// Rows and cells run with x fastest (cell (i, j) is row j * nx + i), at the cell centres. sigma_xy is the
// symmetric part ½ (sigma_xy + sigma_yx). Numbers are written with 17 significant digits, so they read
// back exactly. Files are written to NAME.partial and renamed, so a crash never leaves a complete-looking
// bad file. Units as in CoarseGrainFields (MODEL.md units: d, m̄, sqrt(d / g)).
#pragma once

#include <stdexcept>
#include <string>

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

/// Writes the fields as a VTK ImageData XML file (ASCII) with nx x ny cells and the CSV's arrays as
/// CellData (phi, density, vx, vy, velocity (3 components), shear_rate, pressure, sigma_xx, sigma_xy,
/// sigma_yy, collisional_power, frictional_power) and samples as FieldData.
void writeFieldsVti(const CoarseGrainFields& fields, const std::string& path);
/// Writes the current time averages of cg as .vti.
void writeFieldsVti(const CoarseGrainer& cg, const std::string& path);

}  // namespace furrow
