// Internal to the store: durable file writes, random ids and timestamps. Every failure throws
// StoreError naming the path and the system's cause (disk full, read-only, permission).
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>

namespace shufa::server::detail {

/// `bytes` random bytes from /dev/urandom as 2 * bytes lowercase hex characters.
std::string randomHex(std::size_t bytes);

/// True for exactly `length` characters of 0-9 a-f.
bool isLowercaseHex(const std::string& text, std::size_t length);

/// Now as ISO 8601 UTC with milliseconds: 2025-01-31T12:00:00.000Z.
std::string utcNow();

/// Writes `file` whole or not at all: a temporary beside it, fsync, rename over it. The caller
/// fsyncs the directory (once for many files) to make the new name itself durable.
void writeFileDurably(const std::filesystem::path& file, const void* data, std::size_t size,
                      mode_t mode = 0600);  // the data directory is its user's alone

/// Writes `file` only if it does not exist yet, durably (directory fsynced too). False when it
/// already existed (another process made it first); it is then left as it was.
bool createFileDurably(const std::filesystem::path& file, const void* data, std::size_t size,
                       mode_t mode);

/// The whole file, or nullopt when it does not exist.
std::optional<std::string> readFileIfExists(const std::filesystem::path& file);

/// fsync on a file another writer (a library's save) has closed, so that its bytes are on
/// the disk before it is renamed into place.
void syncFile(const std::filesystem::path& file);

/// fsync on a directory, so that names created or renamed in it survive a power cut.
void syncDirectory(const std::filesystem::path& dir);

/// Creates dir and any missing parents, each made durable in its parent.
void createDirectoriesDurably(const std::filesystem::path& dir);

/// mkdir that fails on an existing directory: false when it exists (an id collision).
bool createDirectoryExclusive(const std::filesystem::path& dir);

/// Throws StoreError unless a file can be created in dir (a clearer message than SQLite's).
void requireWritableDirectory(const std::filesystem::path& dir);

}  // namespace shufa::server::detail
