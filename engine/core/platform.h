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

// Interrupts (SIGINT, SIGTERM, SIGHUP). installInterruptCleanup() makes their handler remove
// every registered temporary file (async-signal-safe unlink) and then end the process by the
// same signal, as the default would; so an interrupted write leaves neither a partial file at the
// output path (outputs are renamed into place whole) nor its temporary beside it.
void installInterruptCleanup();

// While one exists, `path` is removed if the process is interrupted. At most 32 at once
// (more are simply not registered).
class TemporaryFileRegistration {
public:
    explicit TemporaryFileRegistration(const std::filesystem::path& path);
    ~TemporaryFileRegistration();
    TemporaryFileRegistration(const TemporaryFileRegistration&) = delete;
    TemporaryFileRegistration& operator=(const TemporaryFileRegistration&) = delete;

private:
    int slot_ = -1;
};

// Commands that must clean up more than files (the bench's temporary folder, the demo's window)
// defer interrupts: while a DeferredInterrupts exists the handler only removes registered files
// and sets a flag that interruptRequested() reports; the command then stops at a safe point.
class DeferredInterrupts {
public:
    DeferredInterrupts();
    ~DeferredInterrupts();
    DeferredInterrupts(const DeferredInterrupts&) = delete;
    DeferredInterrupts& operator=(const DeferredInterrupts&) = delete;
};
bool interruptRequested();
void throwIfInterrupted(); // throws Interrupted once a deferred interrupt has arrived
int interruptSignal(); // the signal that was received (0: none)

} // namespace meldrt
