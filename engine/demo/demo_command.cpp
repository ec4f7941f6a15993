#include "cli/commands.h"
#include "core/error.h"

namespace meldrt {

int runDemoCommand(int, char**) { throw NotImplementedError("meldrt demo"); }

} // namespace meldrt
