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

#endif
