// Multi-channel EXR output and read-back of AovImage frames, plus the temp-file-and-rename
// helper every image writer uses so that a crash never leaves a half-written file behind.
#pragma once

#include "io/aov_image.h"

#include <filesystem>
#include <functional>

namespace meldrt {

// Channel names written by writeExr and required by readExr, in file order.
inline constexpr const char* kExrChannels[] = {"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "source"};

// Largest image readExr/readPngRgb8 accept (pixels). Guards against absurd sizes in a damaged
// header turning into a multi-gigabyte allocation; 8K frames are far below it.
inline constexpr uint64_t kMaxReadPixels = uint64_t(1) << 26;

// Calls write(temp) with a temporary path next to `file` (".NAME.tmp-PID-N"), fsyncs the result
// and renames it over `file` (atomic replace on POSIX). The parent directory must exist: it is
// never created here. On any failure the temporary file is removed and meldrt::Error is thrown
// with the path and the reason (write signals failure by throwing std::exception).
void writeFileAtomically(const std::filesystem::path& file,
                         const std::function<void(const std::filesystem::path& temp)>& write);

// Writes a scanline, ZIP-compressed EXR with FLOAT channels R,G,B,A (linear colour), Z (ray
// distance, +inf on a miss is kept), N.X,N.Y,N.Z (world normal) and source. Row 0 is the top.
// Throws meldrt::Error (missing directory, I/O failure, inconsistent image).
void writeExr(const std::filesystem::path& file, const AovImage& image);

// Reads a file written by writeExr. All nine channels must be present (missing ones are an
// error, never defaulted); other channels are ignored, HALF/UINT channels are converted to float
// by OpenEXR. Damaged, truncated or non-EXR files throw InputError(file, field, message) with
// field "channel X" or "dataWindow" where one part is to blame, else "".
AovImage readExr(const std::filesystem::path& file);

} // namespace meldrt
