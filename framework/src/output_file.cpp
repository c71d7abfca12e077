#include "powderbed/output_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace powderbed {

namespace fs = std::filesystem;

void writeFileAtomically(const fs::path& path, const std::string& bytes) {
  const fs::path tmp = path.string() + ".part";
  auto fail = [&](const char* what, int err) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw std::runtime_error(path.string() + ": " + what + " (" + std::strerror(err) +
                             "); the file is left as it was");
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail("cannot be written", errno);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      ::close(fd);
      fail("cannot be written", err);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    fail("cannot be flushed to the disk", err);
  }
  if (::close(fd) != 0) fail("cannot be closed", errno);
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) fail("cannot be moved into place", ec.value());
}

}  // namespace powderbed
