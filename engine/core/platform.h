// The only place with operating-system calls: everything else uses the C++ standard library.
#pragma once

#include <cstdint>
#include <filesystem>

namespace meldrt {

// Id of the running process (for unique temporary file names).
uint64_t currentProcessId();

// Flushes a written file's data to the disk before it is renamed into place, so that after a
// power loss the name points to the old or the complete new file. Throws std::system_error.
void syncFileToDisk(const std::filesystem::path& path);

} // namespace meldrt
