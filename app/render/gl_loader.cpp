// furrow — loading the GL 3.3 core functions (see gl_loader.h).
#include "gl_loader.h"

namespace furrow::gl {

#define FURROW_GL_DEFINE(type, name) type name = nullptr;
FURROW_GL_FUNCTIONS(FURROW_GL_DEFINE)
#undef FURROW_GL_DEFINE

std::string load(GetProcAddress getProcAddress) {
    std::string missing;
#define FURROW_GL_LOAD(type, name)                                             \
    name = reinterpret_cast<type>(getProcAddress("gl" #name));                 \
    if (!name) {                                                               \
        missing.append(missing.empty() ? "gl" : ", gl");                       \
        missing.append(#name);                                                 \
    }
    FURROW_GL_FUNCTIONS(FURROW_GL_LOAD)
#undef FURROW_GL_LOAD
    return missing;
}

}  // namespace furrow::gl
