#include "core/platform.h"

#include "core/error.h"

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <system_error>

#ifdef _WIN32
#include <fcntl.h>
#include <io.h>
#include <process.h>
#else
#include <fcntl.h>
#include <unistd.h>
#endif

namespace meldrt {

uint64_t currentProcessId() {
#ifdef _WIN32
    return uint64_t(::_getpid());
#else
    return uint64_t(::getpid());
#endif
}

void syncFileToDisk(const std::filesystem::path& path) {
#ifdef _WIN32
    int fd = ::_wopen(path.c_str(), _O_RDWR | _O_BINARY);
    if (fd < 0) throw std::system_error(errno, std::generic_category(), "cannot reopen temporary file");
    int rc = ::_commit(fd);
    int err = errno;
    ::_close(fd);
#else
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw std::system_error(errno, std::generic_category(), "cannot reopen temporary file");
    int rc = ::fsync(fd);
    int err = errno;
    ::close(fd);
#endif
    if (rc != 0) throw std::system_error(err, std::generic_category(), "flushing the file to disk failed");
}

namespace {

constexpr int kSlots = 32;
constexpr size_t kPathBytes = 4096;
// A slot is published (ready = true) only after its path is written, and cleared before the
// path is reused, so the handler never reads a half-written name.
char g_paths[kSlots][kPathBytes];
std::atomic<bool> g_ready[kSlots];
std::atomic<bool> g_taken[kSlots];
std::atomic<int> g_deferred{0};
volatile std::sig_atomic_t g_signal = 0;

extern "C" void onInterrupt(int sig) {
    for (int i = 0; i < kSlots; ++i)
        if (g_ready[i].load()) ::unlink(g_paths[i]);
    g_signal = sig;
    if (g_deferred.load() > 0) return;
    std::signal(sig, SIG_DFL);
    std::raise(sig);
}

} // namespace

void installInterruptCleanup() {
#ifndef _WIN32
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
        struct sigaction sa{};
        sa.sa_handler = onInterrupt;
        sigemptyset(&sa.sa_mask);
        ::sigaction(sig, &sa, nullptr);
    }
    // Past a file-size limit (ulimit -f) writes fail with EFBIG and the atomic writer removes
    // its temporary, instead of the process being killed mid-write by SIGXFSZ.
    std::signal(SIGXFSZ, SIG_IGN);
#else
    std::signal(SIGINT, onInterrupt);
    std::signal(SIGTERM, onInterrupt);
#endif
}

TemporaryFileRegistration::TemporaryFileRegistration(const std::filesystem::path& path) {
    const std::string name = path.string();
    if (name.size() >= kPathBytes) return;
    for (int i = 0; i < kSlots; ++i) {
        bool expected = false;
        if (!g_taken[i].compare_exchange_strong(expected, true)) continue;
        std::memcpy(g_paths[i], name.c_str(), name.size() + 1);
        g_ready[i].store(true);
        slot_ = i;
        return;
    }
}

TemporaryFileRegistration::~TemporaryFileRegistration() {
    if (slot_ < 0) return;
    g_ready[slot_].store(false);
    g_taken[slot_].store(false);
}

DeferredInterrupts::DeferredInterrupts() { ++g_deferred; }
DeferredInterrupts::~DeferredInterrupts() { --g_deferred; }
bool interruptRequested() { return g_signal != 0; }
int interruptSignal() { return int(g_signal); }
void throwIfInterrupted() {
    if (g_signal != 0) throw Interrupted(int(g_signal));
}

} // namespace meldrt
