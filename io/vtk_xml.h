// furrow — VTK XML files for ParaView in binary, and the .pvd collection that makes a time series of them.
// Arrays go as raw little-endian bytes into one <AppendedData encoding="raw"> block at the end of the file,
// each preceded by its byte count as a UInt64 (header_type="UInt64"); the <DataArray> elements name their
// offset into the block. ParaView and VTK's own readers (vtkXMLImageDataReader, vtkXMLPolyDataReader,
// vtkXMLCollectionReader for the .pvd) read them; tests/vti_reader.h reads them back in the tests.
//
//   furrow::VtkAppendedArrays arrays;
//   text += arrays.array("radius", radii);               // <DataArray ... format="appended" offset="0"/>
//   text += "  </ImageData>\n" + arrays.appendedData() + "</VTKFile>\n";
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace furrow {

/// The arrays of one VTK XML file as appended raw data.
class VtkAppendedArrays {
public:
    /// Adds an array (components values per tuple) and returns its <DataArray .../> element line.
    std::string array(const std::string& name, std::span<const double> values, int components = 1);
    std::string array(const std::string& name, std::span<const std::int32_t> values, int components = 1);
    std::string array(const std::string& name, std::span<const std::int64_t> values, int components = 1);
    /// The <AppendedData> element with every array added so far (put it just before </VTKFile>).
    std::string appendedData() const;

private:
    template <class T>
    std::string add(const std::string& name, const char* type, std::span<const T> values, int components);
    std::string bytes_;  ///< the block after the "_" marker: per array, a UInt64 byte count and the bytes
};

/// `<VTKFile type="TYPE" version="1.0" byte_order="LittleEndian" header_type="UInt64">` and a newline.
std::string vtkFileTag(const char* type);

/// One file of a .pvd collection: its simulated time (unit: sqrt(d/g)) and its path relative to the .pvd.
struct PvdEntry {
    double time = 0;
    std::string file;
};

/// A .pvd collection (VTKFile type="Collection"): ParaView opens it as one time series.
std::string pvdText(std::span<const PvdEntry> entries);

}  // namespace furrow
