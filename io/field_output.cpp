#include "field_output.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <utility>
#include <vector>

namespace furrow {

namespace {

/// Opens NAME.partial, lets write fill it, and renames it to NAME once it is complete.
template <class Write>
void writeAtomically(const std::string& path, Write&& write) {
    const std::string partial = path + ".partial";
    {
        std::ofstream out(partial, std::ios::binary | std::ios::trunc);
        if (!out) throw FieldFileError(path + ": cannot open " + partial + " for writing: " + std::strerror(errno));
        write(out);
        out.flush();
        if (!out) throw FieldFileError(path + ": writing " + partial + " failed (disk full?)");
    }
    std::error_code error;
    std::filesystem::rename(partial, path, error);
    if (error) throw FieldFileError(path + ": cannot rename " + partial + ": " + error.message());
}

/// Shortest exact text of a double (17 significant digits); -0 is written as 0.
void appendNumber(std::string& text, double value) {
    char buffer[32];
    const int n = std::snprintf(buffer, sizeof buffer, "%.17g", value == 0.0 ? 0.0 : value);
    text.append(buffer, static_cast<size_t>(n));
}

std::vector<double> symmetricShear(const CoarseGrainFields& f) {
    std::vector<double> out(f.stressXY.size());
    for (size_t c = 0; c < out.size(); ++c) out[c] = 0.5 * (f.stressXY[c] + f.stressYX[c]);
    return out;
}

}  // namespace

void writeFieldsCsv(const CoarseGrainFields& f, const std::string& path) {
    const std::vector<double> shear = symmetricShear(f);
    writeAtomically(path, [&](std::ofstream& out) {
        out << "x,y,phi,vx,vy,shear_rate,pressure,sigma_xx,sigma_xy,sigma_yy,collisional_power,frictional_power,"
               "samples\n";
        std::string line;
        for (int j = 0; j < f.ny(); ++j)
            for (int i = 0; i < f.nx(); ++i) {
                const size_t c = f.index(i, j);
                line.clear();
                for (double v : {f.x(i), f.y(j), f.packingFraction[c], f.velocityX[c], f.velocityY[c], f.shearRate[c],
                                 f.pressure[c], f.stressXX[c], shear[c], f.stressYY[c], f.collisionalPower[c],
                                 f.frictionalPower[c]}) {
                    appendNumber(line, v);
                    line += ',';
                }
                line += std::to_string(f.samples);
                line += '\n';
                out << line;
            }
    });
}

void writeFieldsCsv(const CoarseGrainer& cg, const std::string& path) { writeFieldsCsv(cg.fields(), path); }

void writeFieldsVti(const CoarseGrainFields& f, const std::string& path) {
    const std::vector<double> shear = symmetricShear(f);
    const auto& s = f.settings;
    writeAtomically(path, [&](std::ofstream& out) {
        std::string text;
        auto number = [&](double v) { appendNumber(text, v); };
        // Cells are the grid's cells: nx x ny cells need (nx + 1) x (ny + 1) points from the grid corner.
        const std::string extent = "0 " + std::to_string(s.nx) + " 0 " + std::to_string(s.ny) + " 0 0";
        text += "<?xml version=\"1.0\"?>\n";
        text += "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n";
        text += "  <ImageData WholeExtent=\"" + extent + "\" Origin=\"";
        number(s.originX);
        text += ' ';
        number(s.originY);
        text += " 0\" Spacing=\"";
        number(s.cellSize);
        text += ' ';
        number(s.cellSize);
        text += " 1\">\n";
        text += "    <FieldData>\n";
        text += "      <DataArray type=\"Int64\" Name=\"samples\" NumberOfTuples=\"1\" format=\"ascii\">" +
                std::to_string(f.samples) + "</DataArray>\n";
        text += "    </FieldData>\n";
        text += "    <Piece Extent=\"" + extent + "\">\n";
        text += "      <PointData>\n      </PointData>\n";
        text += "      <CellData Scalars=\"phi\" Vectors=\"velocity\">\n";
        auto array = [&](const char* name, const std::vector<double>& values) {
            text += "        <DataArray type=\"Float64\" Name=\"";
            text += name;
            text += "\" format=\"ascii\">\n";
            for (size_t c = 0; c < values.size(); ++c) {
                text += (c % 6 == 0) ? "          " : " ";
                number(values[c]);
                if (c % 6 == 5 || c + 1 == values.size()) text += '\n';
            }
            text += "        </DataArray>\n";
        };
        array("phi", f.packingFraction);
        array("density", f.density);
        array("vx", f.velocityX);
        array("vy", f.velocityY);
        text += "        <DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n";
        for (size_t c = 0; c < f.velocityX.size(); ++c) {
            text += "          ";
            number(f.velocityX[c]);
            text += ' ';
            number(f.velocityY[c]);
            text += " 0\n";
        }
        text += "        </DataArray>\n";
        array("shear_rate", f.shearRate);
        array("pressure", f.pressure);
        array("sigma_xx", f.stressXX);
        array("sigma_xy", shear);
        array("sigma_yy", f.stressYY);
        array("collisional_power", f.collisionalPower);
        array("frictional_power", f.frictionalPower);
        text += "      </CellData>\n";
        text += "    </Piece>\n";
        text += "  </ImageData>\n";
        text += "</VTKFile>\n";
        out << text;
    });
}

void writeFieldsVti(const CoarseGrainer& cg, const std::string& path) { writeFieldsVti(cg.fields(), path); }

}  // namespace furrow
