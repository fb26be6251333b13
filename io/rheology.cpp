// furrow — the local rheology of coarse-grained fields (see rheology.h).
#include "rheology.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "field_output.h"
#include "furrow/analysis/rheology.h"
#include "furrow/contact_law.h"
#include "outputs.h"

namespace furrow {

std::string RheologyThresholds::describe() const {
    char text[160];
    std::snprintf(text, sizeof text, "flowing cells: phi >= %g, shear rate >= %g sqrt(g/d), P >= %g m g/d", minPacking, minShearRate,
                  minPressure);
    return text;
}

namespace {

struct CellRheology {
    StressInvariants stress;
    double inertial = 0;
    bool flowing = false;
};

CellRheology cellRheology(double phi, double shearRate, double xx, double xy, double yy, double density, const RheologyThresholds& t) {
    CellRheology c;
    c.stress = stressInvariants(xx, xy, xy, yy);
    c.inertial = inertialNumber(shearRate, c.stress.pressure, 1.0, density);
    c.flowing = c.stress.valid && phi >= t.minPacking && shearRate >= t.minShearRate && c.stress.pressure >= t.minPressure;
    return c;
}

std::string number(double v) {
    char text[40];
    std::snprintf(text, sizeof text, "%.9g", std::isfinite(v) ? v : 0.0);
    return text;
}

}  // namespace

RheologyCells flowingCells(const std::string& fieldsCsv, const RheologyThresholds& thresholds, double polydispersity) {
    RheologyCells cells;
    std::ifstream in(fieldsCsv);
    std::string line;
    if (!in || !std::getline(in, line)) return cells;
    std::map<std::string, std::size_t> column;
    {
        std::stringstream header(line);
        std::size_t k = 0;
        for (std::string name; std::getline(header, name, ',');) column[name] = k++;
    }
    for (const char* need : {"x", "y", "phi", "shear_rate", "sigma_xx", "sigma_xy", "sigma_yy"})
        if (!column.count(need)) return cells;
    const double density = materialDensity(polydispersity);
    std::vector<double> values;
    while (std::getline(in, line)) {
        values.clear();
        std::size_t start = 0;
        for (;;) {
            const std::size_t end = line.find(',', start);
            values.push_back(std::strtod(line.substr(start, end - start).c_str(), nullptr));
            if (end == std::string::npos) break;
            start = end + 1;
        }
        auto at = [&](const char* name) { return column[name] < values.size() ? values[column[name]] : std::nan(""); };
        const CellRheology c = cellRheology(at("phi"), at("shear_rate"), at("sigma_xx"), at("sigma_xy"), at("sigma_yy"), density, thresholds);
        if (!c.flowing) continue;
        cells.x.push_back(at("x")), cells.y.push_back(at("y"));
        cells.inertialNumber.push_back(c.inertial), cells.friction.push_back(c.stress.friction), cells.pressure.push_back(c.stress.pressure);
    }
    return cells;
}

void writeRheologyCsv(const CoarseGrainFields& fields, double polydispersity, const RheologyThresholds& thresholds,
                      const std::string& path) {
    const double density = materialDensity(polydispersity);
    std::ostringstream csv;
    csv << "x,y,phi,shear_rate,pressure,shear_stress,local_friction,inertial_number,principal_angle,flowing\n";
    for (int j = 0; j < fields.ny(); ++j)
        for (int i = 0; i < fields.nx(); ++i) {
            const std::size_t c = fields.index(i, j);
            // The symmetric part of sigma (the CSV's sigma_xy is the xy entry, as fields.csv writes it).
            const double xy = 0.5 * (fields.stressXY[c] + fields.stressYX[c]);
            const CellRheology r = cellRheology(fields.packingFraction[c], fields.shearRate[c], fields.stressXX[c], xy, fields.stressYY[c],
                                                density, thresholds);
            csv << number(fields.x(i)) << "," << number(fields.y(j)) << "," << number(fields.packingFraction[c]) << ","
                << number(fields.shearRate[c]) << "," << number(r.stress.pressure) << "," << number(r.stress.shearStress) << ","
                << number(r.stress.friction) << "," << number(r.inertial) << "," << number(r.stress.principalAngle) << ","
                << (r.flowing ? 1 : 0) << "\n";
        }
    try {
        writeFileAtomic(path, csv.str());
    } catch (const std::exception& error) {
        throw FieldFileError(path + ": " + error.what());
    }
}

ShearBand fieldsShearBand(const CoarseGrainFields& fields, double plowSpeed) {
    if (fields.settings.frame != CoarseGrainFrame::plow || plowSpeed == 0.0) return {};
    const auto& s = fields.settings;
    const BandGrid grid{.originX = s.originX, .originY = s.originY, .cellSize = s.cellSize, .nx = s.nx, .ny = s.ny};
    return shearBand(grid, fields.velocityX, fields.packingFraction, plowSpeed);
}

void writeShearBandCsv(const ShearBand& band, const std::string& path) {
    std::ostringstream csv;
    csv << "x,surface,carried_top,upper,centre,lower,width,valid\n";
    const auto cell = [](double value) { return std::isfinite(value) ? number(value) : std::string(); };
    for (const ShearBandColumn& c : band.columns)
        csv << number(c.x) << "," << cell(c.surface) << "," << cell(c.carriedTop) << "," << cell(c.upper) << "," << cell(c.centre)
            << "," << cell(c.lower) << "," << (c.valid ? number(c.width) : std::string()) << "," << (c.valid ? 1 : 0) << "\n";
    try {
        writeFileAtomic(path, csv.str());
    } catch (const std::exception& error) {
        throw FieldFileError(path + ": " + error.what());
    }
}

}  // namespace furrow
