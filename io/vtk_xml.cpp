// furrow — VTK XML in binary (appended raw data) and .pvd collections (see vtk_xml.h).
#include "vtk_xml.h"

#include <bit>
#include <cstdio>
#include <cstring>

namespace furrow {

static_assert(std::endian::native == std::endian::little, "the VTK files say byte_order=\"LittleEndian\"");

namespace {
/// A number as text that reads back to the same double.
std::string exact(double value) {
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", value);
    return text;
}
}  // namespace

template <class T>
std::string VtkAppendedArrays::add(const std::string& name, const char* type, std::span<const T> values, int components) {
    const std::size_t offset = bytes_.size();
    const std::uint64_t count = values.size_bytes();
    bytes_.append(reinterpret_cast<const char*>(&count), sizeof count);
    if (count > 0) bytes_.append(reinterpret_cast<const char*>(values.data()), count);
    std::string line = "<DataArray type=\"";
    line += type;
    line += "\" Name=\"" + name + "\"";
    if (components != 1) line += " NumberOfComponents=\"" + std::to_string(components) + "\"";
    line += " format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
    return line;
}

std::string VtkAppendedArrays::array(const std::string& name, std::span<const double> values, int components) {
    return add(name, "Float64", values, components);
}
std::string VtkAppendedArrays::array(const std::string& name, std::span<const std::int32_t> values, int components) {
    return add(name, "Int32", values, components);
}
std::string VtkAppendedArrays::array(const std::string& name, std::span<const std::int64_t> values, int components) {
    return add(name, "Int64", values, components);
}

std::string VtkAppendedArrays::appendedData() const {
    std::string out = "  <AppendedData encoding=\"raw\">\n   _";
    out += bytes_;
    out += "\n  </AppendedData>\n";
    return out;
}

std::string vtkFileTag(const char* type) {
    return std::string("<VTKFile type=\"") + type + "\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n";
}

std::string pvdText(std::span<const PvdEntry> entries) {
    std::string out = "<?xml version=\"1.0\"?>\n";
    out += vtkFileTag("Collection");
    out += "  <Collection>\n";
    for (const PvdEntry& e : entries)
        out += "    <DataSet timestep=\"" + exact(e.time) + "\" group=\"\" part=\"0\" file=\"" + e.file + "\"/>\n";
    out += "  </Collection>\n</VTKFile>\n";
    return out;
}

}  // namespace furrow
