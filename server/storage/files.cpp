#include "storage/files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <system_error>

#include "storage/store.hpp"

namespace shufa::server::detail {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void throwErrno(const fs::path& path, const std::string& action, int error) {
  const std::string message =
      path.string() + ": cannot " + action + ": " + std::system_category().message(error);
  if (error == ENOSPC || error == EDQUOT || error == EFBIG) throw StoreFullError(message);
  throw StoreError(message);
}

/// A file descriptor closed on scope exit.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  int get() const { return fd_; }
  /// close(2) reports delayed write errors (NFS, quota), so its result matters.
  int release() {
    const int result = ::close(fd_);
    fd_ = -1;
    return result;
  }

 private:
  int fd_;
};

void writeAll(int fd, const void* data, std::size_t size, const fs::path& path) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  while (size > 0) {
    const ssize_t written = ::write(fd, bytes, size);
    if (written < 0 && errno == EINTR) continue;
    if (written < 0) throwErrno(path, "write", errno);
    bytes += written;
    size -= static_cast<std::size_t>(written);
  }
}

/// Writes and fsyncs a new temporary file beside `file`; returns its path.
fs::path writeSyncedTemporary(const fs::path& file, const void* data, std::size_t size,
                              mode_t mode) {
  // A random suffix keeps two writers of one name (threads or processes) apart.
  const fs::path temporary = file.string() + ".tmp-" + randomHex(4);
  FileDescriptor fd(::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode));
  if (fd.get() < 0) throwErrno(temporary, "create", errno);
  try {
    // open() applies the umask; a token must be 0600 whatever the umask.
    if (::fchmod(fd.get(), mode) != 0) throwErrno(temporary, "set the mode of", errno);
    writeAll(fd.get(), data, size, temporary);
    if (::fsync(fd.get()) != 0) throwErrno(temporary, "fsync", errno);
    if (fd.release() != 0) throwErrno(temporary, "close", errno);
  } catch (...) {
    ::unlink(temporary.c_str());
    throw;
  }
  return temporary;
}

}  // namespace

std::string randomHex(std::size_t bytes) {
  static const fs::path kSource = "/dev/urandom";
  FileDescriptor fd(::open(kSource.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) throwErrno(kSource, "open", errno);
  std::string raw(bytes, '\0');
  std::size_t done = 0;
  while (done < bytes) {
    const ssize_t got = ::read(fd.get(), raw.data() + done, bytes - done);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) throwErrno(kSource, "read", got < 0 ? errno : EIO);
    done += static_cast<std::size_t>(got);
  }
  static const char kDigits[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(2 * bytes);
  for (const char c : raw) {
    const auto byte = static_cast<unsigned char>(c);
    hex += kDigits[byte >> 4];
    hex += kDigits[byte & 0xf];
  }
  return hex;
}

bool isLowercaseHex(const std::string& text, std::size_t length) {
  if (text.size() != length) return false;
  for (const char c : text)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

std::string utcNow() {
  using namespace std::chrono;
  const auto ms = duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count();
  const std::time_t seconds = static_cast<std::time_t>(ms / 1000);
  std::tm utc{};
  ::gmtime_r(&seconds, &utc);
  char text[64];  // room for any int the compiler imagines in the fields
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", utc.tm_year + 1900,
                utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec,
                static_cast<int>(ms % 1000));
  return text;
}

void writeFileDurably(const fs::path& file, const void* data, std::size_t size, mode_t mode) {
  const fs::path temporary = writeSyncedTemporary(file, data, size, mode);
  if (::rename(temporary.c_str(), file.c_str()) != 0) {
    const int error = errno;
    ::unlink(temporary.c_str());
    throwErrno(file, "rename a temporary onto", error);
  }
}

bool createFileDurably(const fs::path& file, const void* data, std::size_t size, mode_t mode) {
  const fs::path temporary = writeSyncedTemporary(file, data, size, mode);
  // link() fails on an existing name where rename() would replace it: the first writer wins.
  const int result = ::link(temporary.c_str(), file.c_str());
  const int error = errno;
  ::unlink(temporary.c_str());
  if (result != 0 && error == EEXIST) return false;
  if (result != 0) throwErrno(file, "create", error);
  syncDirectory(file.parent_path());
  return true;
}

std::optional<std::string> readFileIfExists(const fs::path& file) {
  FileDescriptor fd(::open(file.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0 && errno == ENOENT) return std::nullopt;
  if (fd.get() < 0) throwErrno(file, "open", errno);
  std::string content;
  char buffer[4096];
  for (;;) {
    const ssize_t got = ::read(fd.get(), buffer, sizeof buffer);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) throwErrno(file, "read", errno);
    if (got == 0) return content;
    content.append(buffer, static_cast<std::size_t>(got));
  }
}

void syncFile(const fs::path& file) {
  FileDescriptor fd(::open(file.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) throwErrno(file, "open", errno);
  if (::fsync(fd.get()) != 0) throwErrno(file, "fsync", errno);
}

void syncDirectory(const fs::path& dir) {
  FileDescriptor fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd.get() < 0) throwErrno(dir, "open the directory", errno);
  if (::fsync(fd.get()) != 0) throwErrno(dir, "fsync the directory", errno);
}

void createDirectoriesDurably(const fs::path& dir) {
  std::error_code ignored;  // a stat that fails is answered by mkdir below
  if (fs::is_directory(dir, ignored)) return;
  const fs::path parent = dir.has_parent_path() ? dir.parent_path() : fs::path(".");
  if (parent != dir) createDirectoriesDurably(parent);
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST)
    throwErrno(dir, "create the directory", errno);
  if (!fs::is_directory(dir, ignored))
    throw StoreError(dir.string() + ": cannot use as a directory: a file of that name exists");
  syncDirectory(parent);
}

bool createDirectoryExclusive(const fs::path& dir) {
  if (::mkdir(dir.c_str(), 0755) == 0) return true;
  if (errno == EEXIST) return false;
  throwErrno(dir, "create", errno);
}

void requireWritableDirectory(const fs::path& dir) {
  const fs::path probe = dir / (".write-probe-" + randomHex(4));
  FileDescriptor fd(::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600));
  if (fd.get() < 0) {
    const int error = errno;
    throw StoreError("the data directory " + dir.string() +
                     " is not writable: " + std::system_category().message(error));
  }
  ::unlink(probe.c_str());
}

}  // namespace shufa::server::detail
