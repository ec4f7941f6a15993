// Prelude for headers compiled both as GLSL (GL_EXT_scalar_block_layout) and as C++ with GLM.
// Write shared code in the common subset: GLSL builtins that GLM also provides, and the
// IN/OUT/INOUT macros for parameters (GLSL qualifiers vs C++ references).
#ifndef MELDRT_SHARED_COMMON_H
#define MELDRT_SHARED_COMMON_H

#ifdef __cplusplus
#include <glm/glm.hpp>
#include <cstdint>
#include <limits>
#define SHARED_INFINITY (std::numeric_limits<float>::infinity())
#define MELDRT_NAMESPACE_BEGIN namespace meldrt { namespace gpu { using namespace glm; using uint = std::uint32_t;
#define MELDRT_NAMESPACE_END } }
#define IN(T) const T&
#define OUT(T) T&
#define INOUT(T) T&
#define SHARED_CONST constexpr
#define SHARED_INLINE inline
#else
#define MELDRT_NAMESPACE_BEGIN
#define MELDRT_NAMESPACE_END
#define IN(T) in T
#define OUT(T) out T
#define INOUT(T) inout T
#define SHARED_CONST const
#define SHARED_INLINE
#define SHARED_INFINITY uintBitsToFloat(0x7F800000u)
#endif

// Marks a loop the GPU compiler must keep a loop. Shader compilers unroll loops with constant
// trip counts, and llvmpipe's compile time grows faster than the code: a loop around one
// inlined field sample or buffer fetch keeps one copy of it. Only shaders that enable
// GL_EXT_control_flow_attributes define MELDRT_LOOP_ATTRIBUTES (compute/trace.comp); elsewhere
// (C++, ray-tracing stages) it is empty and the code is unchanged.
#if !defined(__cplusplus) && defined(MELDRT_LOOP_ATTRIBUTES)
#define SHARED_DONT_UNROLL [[dont_unroll]]
#else
#define SHARED_DONT_UNROLL
#endif

// The PIPELINE_* value the shared code branches on. By default the frame's, read at run time; a
// shader specialised for one pipeline (compute/trace.comp: a specialization constant) defines it
// first, so the compiler folds every other pipeline's code away.
#ifndef MELDRT_PIPELINE_OF
#define MELDRT_PIPELINE_OF(fc) ((fc).pipeline)
#endif

#endif
