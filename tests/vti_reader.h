// furrow tests — a minimal XML reader, enough to read back the .vti (writeFieldsVti) and .vtp (vtpText)
// furrow writes, with their binary arrays (appended raw data, io/vtk_xml.h).
// Handles the prolog, comments, start, end and empty-element tags, attributes and the five
// predefined entities; no DTDs, CDATA or namespaces. Throws std::runtime_error on malformed input.
#pragma once

#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace furrow::testing {

struct XmlElement {
    std::string name;
    std::map<std::string, std::string> attributes;
    std::string text;  ///< character data directly inside the element, entities decoded
    std::vector<XmlElement> children;

    /// The first child called name, or throws.
    const XmlElement& child(const std::string& childName) const {
        for (const auto& c : children)
            if (c.name == childName) return c;
        throw std::runtime_error("<" + name + "> has no <" + childName + ">");
    }
    const std::string& attribute(const std::string& key) const {
        const auto it = attributes.find(key);
        if (it == attributes.end()) throw std::runtime_error("<" + name + "> has no attribute " + key);
        return it->second;
    }
};

namespace detail {

inline std::string decodeEntities(const std::string& in) {
    std::string out;
    for (size_t k = 0; k < in.size(); ++k) {
        if (in[k] != '&') {
            out += in[k];
            continue;
        }
        const size_t end = in.find(';', k);
        if (end == std::string::npos) throw std::runtime_error("xml: unterminated entity");
        const std::string entity = in.substr(k + 1, end - k - 1);
        if (entity == "lt") out += '<';
        else if (entity == "gt") out += '>';
        else if (entity == "amp") out += '&';
        else if (entity == "quot") out += '"';
        else if (entity == "apos") out += '\'';
        else throw std::runtime_error("xml: unknown entity &" + entity + ";");
        k = end;
    }
    return out;
}

struct XmlParser {
    const std::string& s;
    size_t at = 0;

    bool isSpace(char c) const { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
    void skipSpace() {
        while (at < s.size() && isSpace(s[at])) ++at;
    }
    void expect(char c) {
        if (at >= s.size() || s[at] != c) throw std::runtime_error(std::string("xml: expected '") + c + "' at " + std::to_string(at));
        ++at;
    }
    std::string name() {
        const size_t begin = at;
        while (at < s.size() && !isSpace(s[at]) && s[at] != '>' && s[at] != '/' && s[at] != '=') ++at;
        if (at == begin) throw std::runtime_error("xml: expected a name at " + std::to_string(at));
        return s.substr(begin, at - begin);
    }
    /// Skips the prolog, processing instructions and comments before the next element or text.
    bool skipMarkup() {
        if (s.compare(at, 2, "<?") == 0) {
            const size_t end = s.find("?>", at);
            if (end == std::string::npos) throw std::runtime_error("xml: unterminated <?");
            at = end + 2;
            return true;
        }
        if (s.compare(at, 4, "<!--") == 0) {
            const size_t end = s.find("-->", at);
            if (end == std::string::npos) throw std::runtime_error("xml: unterminated comment");
            at = end + 3;
            return true;
        }
        return false;
    }
    XmlElement element() {
        XmlElement e;
        expect('<');
        e.name = name();
        for (;;) {
            skipSpace();
            if (at >= s.size()) throw std::runtime_error("xml: unterminated tag <" + e.name);
            if (s[at] == '/') {
                ++at;
                expect('>');
                return e;
            }
            if (s[at] == '>') {
                ++at;
                break;
            }
            const std::string key = name();
            skipSpace();
            expect('=');
            skipSpace();
            const char quote = s[at];
            if (quote != '"' && quote != '\'') throw std::runtime_error("xml: unquoted attribute " + key);
            const size_t end = s.find(quote, at + 1);
            if (end == std::string::npos) throw std::runtime_error("xml: unterminated attribute " + key);
            e.attributes[key] = decodeEntities(s.substr(at + 1, end - at - 1));
            at = end + 1;
        }
        // Content: text, children, comments, up to the matching end tag.
        for (;;) {
            if (at >= s.size()) throw std::runtime_error("xml: <" + e.name + "> not closed");
            if (s[at] != '<') {
                const size_t end = s.find('<', at);
                if (end == std::string::npos) throw std::runtime_error("xml: <" + e.name + "> not closed");
                e.text += decodeEntities(s.substr(at, end - at));
                at = end;
                continue;
            }
            if (skipMarkup()) continue;
            if (s.compare(at, 2, "</") == 0) {
                at += 2;
                const std::string closing = name();
                if (closing != e.name) throw std::runtime_error("xml: <" + e.name + "> closed by </" + closing + ">");
                skipSpace();
                expect('>');
                return e;
            }
            e.children.push_back(element());
        }
    }
    XmlElement document() {
        for (;;) {
            skipSpace();
            if (!skipMarkup()) break;
        }
        XmlElement root = element();
        for (;;) {
            skipSpace();
            if (at >= s.size()) break;
            if (!skipMarkup()) throw std::runtime_error("xml: content after the root element");
        }
        return root;
    }
};

inline std::vector<double> numbers(const std::string& text) {
    std::istringstream in(text);
    std::vector<double> out;
    std::string token;
    while (in >> token) out.push_back(std::stod(token));
    return out;
}

}  // namespace detail

inline XmlElement parseXml(const std::string& text) { return detail::XmlParser{text}.document(); }

/// A VTK XML file as written: the XML tree, and the raw bytes of its <AppendedData encoding="raw"> block
/// (after the "_" marker; empty if it has none). The block is binary, so it is cut off before parsing.
struct VtkXmlFile {
    XmlElement root;
    std::string appended;
};

inline VtkXmlFile readVtkXml(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(path + ": cannot open");
    std::stringstream buffer;
    buffer << in.rdbuf();
    std::string text = buffer.str();
    VtkXmlFile file;
    const size_t block = text.find("<AppendedData");
    if (block != std::string::npos) {
        const size_t tagEnd = text.find('>', block);
        if (tagEnd == std::string::npos || text.find("encoding=\"raw\"", block) > tagEnd)
            throw std::runtime_error(path + ": only raw appended data is read");
        const size_t marker = text.find('_', tagEnd);
        if (marker == std::string::npos) throw std::runtime_error(path + ": appended data without its '_' marker");
        file.appended = text.substr(marker + 1);
        text = text.substr(0, block) + "</VTKFile>\n";
    }
    file.root = parseXml(text);
    if (file.root.name != "VTKFile") throw std::runtime_error(path + ": not a VTK XML file");
    return file;
}

/// The values of a <DataArray> (ascii, or appended raw with a UInt64 byte count before each array) as doubles.
inline std::vector<double> dataArrayValues(const XmlElement& a, const VtkXmlFile& file) {
    const std::string& format = a.attribute("format");
    if (format == "ascii") return detail::numbers(a.text);
    if (format != "appended") throw std::runtime_error("DataArray " + a.attribute("Name") + ": format " + format + " is not read");
    if (file.root.attribute("header_type") != "UInt64" || file.root.attribute("byte_order") != "LittleEndian")
        throw std::runtime_error("appended data must have header_type UInt64, little endian");
    const size_t offset = std::stoull(a.attribute("offset"));
    std::uint64_t bytes = 0;
    if (offset + sizeof bytes > file.appended.size()) throw std::runtime_error("DataArray " + a.attribute("Name") + ": offset past the data");
    std::memcpy(&bytes, file.appended.data() + offset, sizeof bytes);
    if (offset + sizeof bytes + bytes > file.appended.size()) throw std::runtime_error("DataArray " + a.attribute("Name") + ": runs past the data");
    const char* data = file.appended.data() + offset + sizeof bytes;
    const std::string& type = a.attribute("type");
    std::vector<double> out;
    auto decode = [&](auto sample) {
        using T = decltype(sample);
        if (bytes % sizeof(T) != 0) throw std::runtime_error("DataArray " + a.attribute("Name") + ": not whole values");
        for (size_t k = 0; k < bytes / sizeof(T); ++k) {
            T value;
            std::memcpy(&value, data + k * sizeof(T), sizeof(T));
            out.push_back(static_cast<double>(value));
        }
    };
    if (type == "Float64") decode(double{});
    else if (type == "Float32") decode(float{});
    else if (type == "Int64") decode(std::int64_t{});
    else if (type == "Int32") decode(std::int32_t{});
    else throw std::runtime_error("DataArray type " + type + " is not read");
    return out;
}

/// One array of a VTK file read back.
struct VtkArray {
    int components = 1;
    std::vector<double> values;
};

/// Every <DataArray> directly inside holder, by name.
inline void readArrays(const XmlElement& holder, const VtkXmlFile& file, std::map<std::string, VtkArray>& into) {
    for (const auto& a : holder.children) {
        if (a.name != "DataArray") continue;
        VtkArray array;
        const auto it = a.attributes.find("NumberOfComponents");
        if (it != a.attributes.end()) array.components = std::stoi(it->second);
        array.values = dataArrayValues(a, file);
        into[a.attribute("Name")] = std::move(array);
    }
}

/// A .vti read back: extent, origin, spacing and the arrays of CellData, PointData and FieldData.
struct VtiFile {
    std::vector<int> wholeExtent;       ///< x0 x1 y0 y1 z0 z1
    std::vector<double> origin, spacing;
    using Array = VtkArray;
    std::map<std::string, Array> cellData, pointData, fieldData;
    std::string format;  ///< the format of the cell data arrays ("appended" or "ascii")
};

inline VtiFile readVti(const std::string& path) {
    const VtkXmlFile file = readVtkXml(path);
    if (file.root.attribute("type") != "ImageData") throw std::runtime_error(path + ": not a VTK ImageData file");
    const XmlElement& image = file.root.child("ImageData");
    VtiFile out;
    for (double v : detail::numbers(image.attribute("WholeExtent"))) out.wholeExtent.push_back(static_cast<int>(v));
    out.origin = detail::numbers(image.attribute("Origin"));
    out.spacing = detail::numbers(image.attribute("Spacing"));
    for (const auto& c : image.children) {
        if (c.name == "FieldData") readArrays(c, file, out.fieldData);
        if (c.name != "Piece") continue;
        for (const auto& d : c.children) {
            if (d.name == "CellData") {
                readArrays(d, file, out.cellData);
                for (const auto& a : d.children)
                    if (a.name == "DataArray") out.format = a.attribute("format");
            }
            if (d.name == "PointData") readArrays(d, file, out.pointData);
        }
    }
    return out;
}

/// A .vtp read back: the point count, the points, the point data and the field data.
struct VtpFile {
    int points = 0, verts = 0;
    std::map<std::string, VtkArray> pointData, fieldData, pointsArray, verts_;
    std::string format;  ///< the format of the point data arrays
};

inline VtpFile readVtp(const std::string& path) {
    const VtkXmlFile file = readVtkXml(path);
    if (file.root.attribute("type") != "PolyData") throw std::runtime_error(path + ": not a VTK PolyData file");
    const XmlElement& poly = file.root.child("PolyData");
    const XmlElement& piece = poly.child("Piece");
    VtpFile out;
    for (const auto& c : poly.children)
        if (c.name == "FieldData") readArrays(c, file, out.fieldData);
    out.points = std::stoi(piece.attribute("NumberOfPoints"));
    out.verts = std::stoi(piece.attribute("NumberOfVerts"));
    for (const auto& c : piece.children) {
        if (c.name == "Points") readArrays(c, file, out.pointsArray);
        if (c.name == "Verts") readArrays(c, file, out.verts_);
        if (c.name == "PointData") {
            readArrays(c, file, out.pointData);
            for (const auto& a : c.children)
                if (a.name == "DataArray") out.format = a.attribute("format");
        }
    }
    return out;
}

}  // namespace furrow::testing
