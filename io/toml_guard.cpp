// furrow — the toml++ guard (io/toml_guard.h): a small TOML lexer that knows strings, comments, table
// headers and the brackets of values, and nothing else (toml++ does the parsing).
#include "toml_guard.h"

#include <cctype>

#include <string>

#include "scene_file.h"

namespace furrow {

namespace {

bool bareKeyCharacter(char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
}

std::string printable(char c) {
    if (c == '\n') return "a line break";
    if (c == '\r') return "a carriage return";
    if (c == '\t') return "a tab";
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return "a control character";
    return std::string("'") + c + "'";
}

}  // namespace

void guardTomlText(const std::string& text, const std::string& sourceName) {
    enum class Mode { normal, comment, basic, literal, multiBasic, multiLiteral };
    Mode mode = Mode::normal;
    int line = 1;
    std::string open;        // the open '[' and '{' of values, innermost last (arrays may span lines)
    bool header = false;     // inside a [table] or [[array of tables]] header
    bool lineStart = true;   // nothing but blanks before this point on the line (normal mode)
    const size_t n = text.size();
    auto refuse = [&](const std::string& why) { throw SceneFileError(sourceName + ":" + std::to_string(line) + ": " + why); };
    auto quotes = [&](size_t at, char q) {
        size_t count = 0;
        while (at + count < n && text[at + count] == q) ++count;
        return count;
    };
    size_t i = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
    for (; i < n; ++i) {
        const char c = text[i];
        if (c == '\n') {
            ++line;
            // A single-line string or a header left open is a TOML error that toml++ reports.
            if (mode == Mode::comment || mode == Mode::basic || mode == Mode::literal) mode = Mode::normal;
            if (mode == Mode::normal) {
                header = false;
                lineStart = true;
            }
            continue;
        }
        switch (mode) {
            case Mode::comment: continue;
            case Mode::basic:
                if (c == '\\') ++i;
                else if (c == '"') mode = Mode::normal;
                continue;
            case Mode::literal:
                if (c == '\'') mode = Mode::normal;
                continue;
            case Mode::multiBasic:
                if (c == '\\') {
                    if (i + 1 < n && text[i + 1] == '\n') ++line;
                    ++i;
                } else if (c == '"') {
                    // Up to two quotes may stand before the closing three.
                    const size_t run = quotes(i, '"');
                    if (run >= 3) mode = Mode::normal;
                    i += run - 1;
                }
                continue;
            case Mode::multiLiteral:
                if (c == '\'') {
                    const size_t run = quotes(i, '\'');
                    if (run >= 3) mode = Mode::normal;
                    i += run - 1;
                }
                continue;
            case Mode::normal: break;
        }
        if (static_cast<unsigned char>(c) >= 0x80)
            refuse("a character outside ASCII outside a string or comment (scene keys are ASCII; quote the text)");
        const bool wasLineStart = lineStart;
        if (c != ' ' && c != '\t' && c != '\r') lineStart = false;
        // A quote right after a bare key or value character (`x = 1.'m`, `x = a"b"`) opens no string for
        // toml++, which goes on reading the value's text there (and reaches its non-ASCII whitespace test):
        // TOML has no such construct but a dotted key's `.'b'`, which a key name's letter precedes.
        if ((c == '"' || c == '\'') && i > 0) {
            const char before = text[i - 1];
            const bool afterNumber = before == '.' && i > 1 && std::isdigit(static_cast<unsigned char>(text[i - 2]));
            if (bareKeyCharacter(before) || before == '+' || afterNumber)
                refuse(std::string("a quote right after ") + printable(before) +
                       "; a string starts after '=', a space, '[', '{' or ','");
        }
        switch (c) {
            case '#': mode = Mode::comment; break;
            case '"':
                if (quotes(i, '"') >= 3) {
                    mode = Mode::multiBasic;
                    i += 2;
                } else {
                    mode = Mode::basic;
                }
                break;
            case '\'':
                if (quotes(i, '\'') >= 3) {
                    mode = Mode::multiLiteral;
                    i += 2;
                } else {
                    mode = Mode::literal;
                }
                break;
            case '[':
                if (wasLineStart && open.empty() && !header) {
                    header = true;
                    size_t j = i + 1;
                    if (j < n && text[j] == '[') ++j;
                    while (j < n && (text[j] == ' ' || text[j] == '\t')) ++j;
                    if (j < n && !bareKeyCharacter(text[j]) && text[j] != '"' && text[j] != '\'' && text[j] != ']')
                        refuse("a table header starts with " + printable(text[j]) +
                               "; expected a key such as [plow] or [[grains.list]]");
                    i = j - 1;
                } else if (!header) {
                    open.push_back('[');
                }
                break;
            case ']':
                if (header) {
                    header = false;
                    if (i + 1 < n && text[i + 1] == ']') ++i;
                } else if (!open.empty()) {
                    if (open.back() != '[') refuse("a ']' closes an inline table opened with '{'; close it with '}'");
                    open.pop_back();
                }
                break;
            case '{': open.push_back('{'); break;
            case '}':
                if (!open.empty()) {
                    if (open.back() != '{') refuse("a '}' closes an array opened with '['; close it with ']'");
                    open.pop_back();
                }
                break;
            default: break;
        }
    }
}

}  // namespace furrow
