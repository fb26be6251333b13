// furrow tests — a minimal XML reader, enough to parse a .vti written by writeFieldsVti back.
// Handles the prolog, comments, start, end and empty-element tags, attributes and the five
// predefined entities; no DTDs, CDATA or namespaces. Throws std::runtime_error on malformed input.
#pragma once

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

/// A .vti read back: extent, origin, spacing and the arrays of CellData, PointData and FieldData.
struct VtiFile {
    std::vector<int> wholeExtent;       ///< x0 x1 y0 y1 z0 z1
    std::vector<double> origin, spacing;
    struct Array {
        int components = 1;
        std::vector<double> values;
    };
    std::map<std::string, Array> cellData, pointData, fieldData;
};

inline VtiFile readVti(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(path + ": cannot open");
    std::stringstream buffer;
    buffer << in.rdbuf();
    const XmlElement root = parseXml(buffer.str());
    if (root.name != "VTKFile" || root.attribute("type") != "ImageData")
        throw std::runtime_error(path + ": not a VTK ImageData file");
    const XmlElement& image = root.child("ImageData");
    VtiFile out;
    for (double v : detail::numbers(image.attribute("WholeExtent"))) out.wholeExtent.push_back(static_cast<int>(v));
    out.origin = detail::numbers(image.attribute("Origin"));
    out.spacing = detail::numbers(image.attribute("Spacing"));
    auto arrays = [](const XmlElement& holder, std::map<std::string, VtiFile::Array>& into) {
        for (const auto& a : holder.children) {
            if (a.name != "DataArray") continue;
            if (a.attribute("format") != "ascii") throw std::runtime_error("only ascii DataArrays are read");
            VtiFile::Array array;
            const auto it = a.attributes.find("NumberOfComponents");
            if (it != a.attributes.end()) array.components = std::stoi(it->second);
            array.values = detail::numbers(a.text);
            into[a.attribute("Name")] = std::move(array);
        }
    };
    for (const auto& c : image.children) {
        if (c.name == "FieldData") arrays(c, out.fieldData);
        if (c.name != "Piece") continue;
        for (const auto& d : c.children) {
            if (d.name == "CellData") arrays(d, out.cellData);
            if (d.name == "PointData") arrays(d, out.pointData);
        }
    }
    return out;
}

}  // namespace furrow::testing
