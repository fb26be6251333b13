#include "field_output.h"

#include "vtk_xml.h"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <utility>
#include <vector>

#include "furrow/field_table.h"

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

}  // namespace

void writeFieldsCsv(const CoarseGrainFields& f, const std::string& path) {
    // Columns: the cell centre, the field table's CSV columns in table order, the sample count.
    std::vector<const FieldInfo*> columns;
    for (const FieldInfo& field : fieldTable())
        if (field.written() && field.inCsv) columns.push_back(&field);
    writeAtomically(path, [&](std::ofstream& out) {
        std::string line = "x,y,";
        for (const FieldInfo* field : columns) line += std::string(field->column) + ',';
        out << line << "samples\n";
        for (int j = 0; j < f.ny(); ++j)
            for (int i = 0; i < f.nx(); ++i) {
                const size_t c = f.index(i, j);
                line.clear();
                appendNumber(line, f.x(i));
                line += ',';
                appendNumber(line, f.y(j));
                line += ',';
                for (const FieldInfo* field : columns) {
                    appendNumber(line, field->value(f, c));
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
    const auto& s = f.settings;
    writeAtomically(path, [&](std::ofstream& out) {
        std::string text;
        auto number = [&](double v) { appendNumber(text, v); };
        // Cells are the grid's cells: nx x ny cells need (nx + 1) x (ny + 1) points from the grid corner.
        const std::string extent = "0 " + std::to_string(s.nx) + " 0 " + std::to_string(s.ny) + " 0 0";
        text += "<?xml version=\"1.0\"?>\n";
        text += vtkFileTag("ImageData");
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
        // The field table's written fields, in table order, then the velocity as a vector (for glyphs), as
        // binary arrays appended after the XML (vtk_xml.h).
        VtkAppendedArrays arrays;
        const size_t cells = f.packingFraction.size();
        std::vector<double> values(cells);
        for (const FieldInfo& field : fieldTable()) {
            if (!field.written()) continue;
            for (size_t c = 0; c < cells; ++c) values[c] = field.value(f, c);
            text += "        " + arrays.array(field.column, values);
        }
        std::vector<double> velocity(3 * f.velocityX.size(), 0.0);
        for (size_t c = 0; c < f.velocityX.size(); ++c) velocity[3 * c] = f.velocityX[c], velocity[3 * c + 1] = f.velocityY[c];
        text += "        " + arrays.array("velocity", velocity, 3);
        text += "      </CellData>\n";
        text += "    </Piece>\n";
        text += "  </ImageData>\n";
        text += arrays.appendedData();
        text += "</VTKFile>\n";
        out << text;
    });
}

void writeFieldsVti(const CoarseGrainer& cg, const std::string& path) { writeFieldsVti(cg.fields(), path); }

namespace {

/// The arrays of CoarseGrainFields as a checkpoint stores them, in the field-block file's order, and
/// how parts combine: `mean` arrays are time averages of per-sample fields (the parts' means weighted by
/// their sample counts); the others are derived from them (velocity from momentum and density, the
/// strain and shear rates from the velocity, the pressure from the stress: see combineFields).
struct StoredArray {
    std::vector<double> CoarseGrainFields::*array;
    bool mean;
};
constexpr StoredArray kStoredArrays[] = {
    {&CoarseGrainFields::packingFraction, true},  {&CoarseGrainFields::density, true},
    {&CoarseGrainFields::velocityX, false},       {&CoarseGrainFields::velocityY, false},
    {&CoarseGrainFields::strainRateXX, false},    {&CoarseGrainFields::strainRateXY, false},
    {&CoarseGrainFields::strainRateYY, false},    {&CoarseGrainFields::shearRate, false},
    {&CoarseGrainFields::stressXX, true},         {&CoarseGrainFields::stressXY, true},
    {&CoarseGrainFields::stressYX, true},         {&CoarseGrainFields::stressYY, true},
    {&CoarseGrainFields::kineticStressXX, true},  {&CoarseGrainFields::kineticStressXY, true},
    {&CoarseGrainFields::kineticStressYY, true},  {&CoarseGrainFields::pressure, false},
    {&CoarseGrainFields::collisionalPower, true}, {&CoarseGrainFields::frictionalPower, true},
};

std::vector<std::vector<double>*> arrays(CoarseGrainFields& f) {
    std::vector<std::vector<double>*> out;
    for (const auto& stored : kStoredArrays) out.push_back(&(f.*stored.array));
    return out;
}

bool sameGrid(const CoarseGrainSettings& a, const CoarseGrainSettings& b) {
    return a.originX == b.originX && a.originY == b.originY && a.cellSize == b.cellSize && a.nx == b.nx && a.ny == b.ny &&
           a.frame == b.frame && a.kernel == b.kernel && a.width == b.width;
}

}  // namespace

CoarseGrainFields combineFields(const std::vector<CoarseGrainFields>& parts, double domainLength) {
    if (parts.empty()) throw FieldFileError("combineFields: no parts");
    CoarseGrainFields out;
    out.settings = parts.front().settings;
    for (const auto& part : parts)
        if (part.samples > 0) {
            out.settings = part.settings;
            break;
        }
    const auto& s = out.settings;
    const size_t cells = static_cast<size_t>(s.nx) * static_cast<size_t>(s.ny);
    for (auto* v : arrays(out)) v->assign(cells, 0.0);
    std::vector<double> momentumX(cells, 0.0), momentumY(cells, 0.0);
    for (const auto& part : parts) {
        if (part.samples == 0) continue;  // an empty part may carry default settings
        if (!sameGrid(part.settings, s)) throw FieldFileError("combineFields: the parts have different grids");
        if (part.density.size() != cells) throw FieldFileError("combineFields: a part has the wrong number of cells");
        out.samples += part.samples;
        const double n = static_cast<double>(part.samples);
        for (size_t c = 0; c < cells; ++c) {
            momentumX[c] += n * part.density[c] * part.velocityX[c];
            momentumY[c] += n * part.density[c] * part.velocityY[c];
        }
        for (const auto& stored : kStoredArrays) {
            if (!stored.mean) continue;
            const std::vector<double>& from = part.*stored.array;
            std::vector<double>& to = out.*stored.array;
            for (size_t c = 0; c < cells; ++c) to[c] += n * from[c];
        }
    }
    if (out.samples == 0) return out;
    const double inverse = 1.0 / static_cast<double>(out.samples);
    for (size_t c = 0; c < cells; ++c) {
        if (out.density[c] > 0) {
            out.velocityX[c] = momentumX[c] / out.density[c];
            out.velocityY[c] = momentumY[c] / out.density[c];
        }
        for (const auto& stored : kStoredArrays)
            if (stored.mean) (out.*stored.array)[c] *= inverse;
        out.pressure[c] = 0.5 * (out.stressXX[c] + out.stressYY[c]);
    }

    velocityGradient(out, s, domainLength);
    return out;
}

namespace {

constexpr char kBlockMagic[8] = {'F', 'U', 'R', 'C', 'G', 'B', 'K', '1'};

template <class T>
void put(std::string& out, T value) {
    out.append(reinterpret_cast<const char*>(&value), sizeof value);
}

struct Reader {
    const std::string& bytes;
    const std::string& path;
    size_t at = 0;
    template <class T>
    T get() {
        T value;
        if (at + sizeof value > bytes.size()) throw FieldFileError(path + ": truncated field checkpoint");
        std::memcpy(&value, bytes.data() + at, sizeof value);
        at += sizeof value;
        return value;
    }
};

void putGrid(std::string& out, const CoarseGrainSettings& g) {
    put(out, g.originX);
    put(out, g.originY);
    put(out, g.cellSize);
    put(out, static_cast<std::int32_t>(g.nx));
    put(out, static_cast<std::int32_t>(g.ny));
    put(out, static_cast<std::int32_t>(g.frame));
    put(out, static_cast<std::int32_t>(g.kernel));
    put(out, g.width);
}

CoarseGrainSettings getGrid(Reader& in) {
    CoarseGrainSettings g;
    g.originX = in.get<double>();
    g.originY = in.get<double>();
    g.cellSize = in.get<double>();
    g.nx = in.get<std::int32_t>();
    g.ny = in.get<std::int32_t>();
    g.frame = static_cast<CoarseGrainFrame>(in.get<std::int32_t>());
    g.kernel = static_cast<CoarseGrainKernel>(in.get<std::int32_t>());
    g.width = in.get<double>();
    if (g.nx <= 0 || g.ny <= 0 || static_cast<double>(g.nx) * g.ny > 4e7) throw FieldFileError(in.path + ": bad grid size");
    return g;
}

}  // namespace

std::string fieldBlocksBytes(const CoarseGrainSettings& grid, std::int64_t step, std::int64_t samplesPerBlock,
                             const std::vector<FieldBlock>& blocks) {
    std::string out(kBlockMagic, sizeof kBlockMagic);
    putGrid(out, grid);
    put(out, step);
    put(out, samplesPerBlock);
    put(out, static_cast<std::int64_t>(blocks.size()));
    const size_t cells = static_cast<size_t>(grid.nx) * static_cast<size_t>(grid.ny);
    for (const auto& block : blocks) {
        if (!sameGrid(block.fields.settings, grid)) throw FieldFileError("fieldBlocksBytes: a block has another grid");
        put(out, block.firstTime);
        put(out, block.lastTime);
        put(out, block.fields.samples);
        auto copy = block.fields;
        for (auto* v : arrays(copy)) {
            if (v->size() != cells) throw FieldFileError("fieldBlocksBytes: a block has the wrong number of cells");
            out.append(reinterpret_cast<const char*>(v->data()), cells * sizeof(double));
        }
    }
    return out;
}

FieldBlockFile parseFieldBlocks(const std::string& bytes, const std::string& path) {
    if (bytes.size() < sizeof kBlockMagic || std::memcmp(bytes.data(), kBlockMagic, sizeof kBlockMagic) != 0)
        throw FieldFileError(path + ": not a furrow field checkpoint");
    Reader in{bytes, path, sizeof kBlockMagic};
    FieldBlockFile file;
    file.grid = getGrid(in);
    file.step = in.get<std::int64_t>();
    file.samplesPerBlock = in.get<std::int64_t>();
    const auto count = in.get<std::int64_t>();
    const size_t cells = static_cast<size_t>(file.grid.nx) * static_cast<size_t>(file.grid.ny);
    if (count < 0 || static_cast<double>(count) * static_cast<double>(cells) * 8 > static_cast<double>(bytes.size()))
        throw FieldFileError(path + ": bad block count");
    for (std::int64_t b = 0; b < count; ++b) {
        FieldBlock block;
        block.firstTime = in.get<double>();
        block.lastTime = in.get<double>();
        block.fields.settings = file.grid;
        block.fields.samples = in.get<std::int64_t>();
        for (auto* v : arrays(block.fields)) {
            v->resize(cells);
            if (in.at + cells * sizeof(double) > bytes.size()) throw FieldFileError(path + ": truncated field checkpoint");
            std::memcpy(v->data(), bytes.data() + in.at, cells * sizeof(double));
            in.at += cells * sizeof(double);
        }
        file.blocks.push_back(std::move(block));
    }
    if (in.at != bytes.size()) throw FieldFileError(path + ": trailing bytes in field checkpoint");
    return file;
}

}  // namespace furrow
