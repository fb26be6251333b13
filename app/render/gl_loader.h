// furrow — the few OpenGL 3.3 core functions the renderer uses, loaded through the context's
// GetProcAddress (OSMesaGetProcAddress headless, SDL_GL_GetProcAddress in a window), so the
// renderer links no GL library and one binary works with either.
#pragma once

#include <GL/glcorearb.h>

#include <string>

// X(type, name): every function the renderer calls, as furrow::gl::name.
#define FURROW_GL_FUNCTIONS(X)                                      \
    X(PFNGLGETSTRINGPROC, GetString)                                \
    X(PFNGLGETERRORPROC, GetError)                                  \
    X(PFNGLGETFLOATVPROC, GetFloatv)                                \
    X(PFNGLVIEWPORTPROC, Viewport)                                  \
    X(PFNGLSCISSORPROC, Scissor)                                    \
    X(PFNGLCLEARCOLORPROC, ClearColor)                              \
    X(PFNGLCLEARPROC, Clear)                                        \
    X(PFNGLENABLEPROC, Enable)                                      \
    X(PFNGLDISABLEPROC, Disable)                                    \
    X(PFNGLBLENDFUNCPROC, BlendFunc)                                \
    X(PFNGLFINISHPROC, Finish)                                      \
    X(PFNGLREADPIXELSPROC, ReadPixels)                              \
    X(PFNGLPIXELSTOREIPROC, PixelStorei)                            \
    X(PFNGLCREATESHADERPROC, CreateShader)                          \
    X(PFNGLSHADERSOURCEPROC, ShaderSource)                          \
    X(PFNGLCOMPILESHADERPROC, CompileShader)                        \
    X(PFNGLGETSHADERIVPROC, GetShaderiv)                            \
    X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                  \
    X(PFNGLDELETESHADERPROC, DeleteShader)                          \
    X(PFNGLCREATEPROGRAMPROC, CreateProgram)                        \
    X(PFNGLATTACHSHADERPROC, AttachShader)                          \
    X(PFNGLLINKPROGRAMPROC, LinkProgram)                            \
    X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                          \
    X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                \
    X(PFNGLUSEPROGRAMPROC, UseProgram)                              \
    X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                        \
    X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)              \
    X(PFNGLUNIFORM1IPROC, Uniform1i)                                \
    X(PFNGLUNIFORM1FPROC, Uniform1f)                                \
    X(PFNGLUNIFORM2FPROC, Uniform2f)                                \
    X(PFNGLUNIFORM4FPROC, Uniform4f)                                \
    X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                    \
    X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                    \
    X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)              \
    X(PFNGLGENBUFFERSPROC, GenBuffers)                              \
    X(PFNGLBINDBUFFERPROC, BindBuffer)                              \
    X(PFNGLBUFFERDATAPROC, BufferData)                              \
    X(PFNGLBUFFERSUBDATAPROC, BufferSubData)                        \
    X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                        \
    X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)    \
    X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)            \
    X(PFNGLDRAWARRAYSPROC, DrawArrays)                              \
    X(PFNGLDRAWELEMENTSPROC, DrawElements)                          \
    X(PFNGLGENTEXTURESPROC, GenTextures)                            \
    X(PFNGLBINDTEXTUREPROC, BindTexture)                            \
    X(PFNGLDELETETEXTURESPROC, DeleteTextures)                      \
    X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                        \
    X(PFNGLTEXIMAGE2DPROC, TexImage2D)                              \
    X(PFNGLTEXPARAMETERIPROC, TexParameteri)

namespace furrow::gl {

#define FURROW_GL_DECLARE(type, name) extern type name;
FURROW_GL_FUNCTIONS(FURROW_GL_DECLARE)
#undef FURROW_GL_DECLARE

/// A context's function lookup (returns nullptr for an unknown name).
using GetProcAddress = void* (*)(const char* name);

/// Loads every function; returns the names that could not be found (empty: all loaded).
std::string load(GetProcAddress getProcAddress);

}  // namespace furrow::gl
