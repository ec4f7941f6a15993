#include "cli/commands.h"
#include "core/error.h"

namespace meldrt {

int runBenchCommand(int, char**) { throw NotImplementedError("meldrt bench"); }

} // namespace meldrt
