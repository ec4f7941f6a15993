#include "core/platform.h"

#include <cerrno>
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

} // namespace meldrt
