// On-disk cache of mesh SDF grids (buildMeshSdf is seconds at high resolutions; a cache hit is
// one file read).
//
// One binary file per key, "<cacheDir>/mesh-sdf-<16 hex digits>.bin". The key is a 64-bit
// FNV-1a hash of the cache format version, the OpenVDB library version, the resolution, the
// band width, the sign method and the mesh's positions and triangles (normals do not affect
// the field). File
// layout, native byte order (the cache is local to a machine):
//   char[8]  magic "MELDSDF\0"
//   uint32   format version (kSdfCacheFormatVersion)
//   uint32   resolution n
//   uint64   key
//   uint64   value count (n^3)
//   uint64   FNV-1a 64 checksum of the value bytes
//   float[n^3] values in DenseGrid order
// A file is used only when its size, every header field and the checksum match the request
// and every value is finite and within the band; anything else (missing, truncated, corrupt,
// another key's file) is rebuilt and overwritten, silently. Files are written to a temporary
// name and renamed into place, so readers never see half a file and concurrent writers of one
// key simply race to an identical result.
#pragma once

#include "scene/mesh.h"
#include "sdf/dense_grid.h"
#include "sdf/sdf_sign.h"

#include <cstdint>
#include <filesystem>
#include <string>

namespace meldrt {

// 2: the sign method joined the key, and the default sign (winding) changes open meshes' grids.
inline constexpr uint32_t kSdfCacheFormatVersion = 2;

enum class SdfCacheOutcome {
    Hit,           // read from a valid cache file; nothing was built
    Built,         // no usable file (see SdfCacheReport::reason): built and stored
    BuiltUncached, // built but not stored: caching is off (empty cacheDir) or the write failed
};

// What loadOrBuildMeshSdf did, for callers and tests that care.
struct SdfCacheReport {
    SdfCacheOutcome outcome = SdfCacheOutcome::BuiltUncached;
    std::filesystem::path file; // the key's cache file; empty when caching is off
    std::string reason;         // why an existing file was rejected or the write failed; else empty
};

uint64_t meshSdfCacheKey(const Mesh& mesh, uint32_t resolution, float bandObject, SdfSign sign = SdfSign::Winding);
std::filesystem::path meshSdfCacheFile(const std::filesystem::path& cacheDir, uint64_t key);

// buildMeshSdf(mesh, resolution, bandObject, sign) through the cache in cacheDir (created if missing;
// an empty path turns caching off). Invalid inputs throw Error exactly as buildMeshSdf does.
// Cache problems never fail the call: an unusable file is rebuilt, and a directory that cannot
// be created or written only disables caching, with one warning on stderr per process.
DenseGrid loadOrBuildMeshSdf(const Mesh& mesh, uint32_t resolution, float bandObject,
                             const std::filesystem::path& cacheDir, SdfCacheReport* report = nullptr,
                             SdfSign sign = SdfSign::Winding);

// $MELDRT_CACHE_DIR if set and non-empty; else $XDG_CACHE_HOME/meldrt if that is an absolute
// path (the XDG spec says to ignore relative ones); else $HOME/.cache/meldrt if HOME is set;
// else "meldrt-cache" in the system temporary directory (/tmp if even that is unknown).
std::filesystem::path defaultSdfCacheDir();

} // namespace meldrt
