// furrow — the renderer's error type, in a header free of GL declarations (GL/osmesa.h users include it).
#pragma once

#include <stdexcept>

namespace furrow::render {

/// A GL context without what the renderer needs, or a shader that does not compile.
class RenderError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

}  // namespace furrow::render
