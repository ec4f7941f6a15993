// Bounds on JSON input that hold before any parser runs (scene files and glTF alike).
#pragma once

#include <string>
#include <string_view>

namespace meldrt {

// Throws InputError(file) when arrays/objects nest deeper than maxDepth (strings are skipped,
// escapes honoured). Linear time and constant memory, so it can run before any recursive or
// per-level JSON code.
void checkJsonNesting(std::string_view text, int maxDepth, const std::string& file);

} // namespace meldrt
