// The binary model files (order model, classifier): plain numbers in this machine's byte
// order behind a magic line, read whole and checked as they are read, so that a model loads
// in milliseconds instead of being parsed from text.
#pragma once

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace shufa::core {

/// A binary file that is cut short, of another kind, or of another byte order.
class BinaryFormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Builds a file: the magic, a byte-order mark, then values and arrays.
class BinaryWriter {
 public:
  explicit BinaryWriter(const std::string& magic);
  template <typename T>
  void value(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    raw(&v, sizeof(T));
  }
  /// The count as a uint64, then the elements.
  template <typename T>
  void array(const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    value<uint64_t>(values.size());
    raw(values.data(), values.size() * sizeof(T));
  }
  void text(const std::string& s);
  /// Writes the whole file through a temporary beside it; throws BinaryFormatError.
  void save(const std::filesystem::path& file) const;

 private:
  void raw(const void* data, size_t bytes);
  std::string bytes_;
};

/// Whether `file` begins with `magic` (false when it cannot be read).
bool hasMagic(const std::filesystem::path& file, const std::string& magic);

/// Reads a file written by BinaryWriter; every read past the end, or an array longer than
/// `max_count`, throws BinaryFormatError.
class BinaryReader {
 public:
  BinaryReader(const std::filesystem::path& file, const std::string& magic);
  template <typename T>
  T value() {
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    std::memcpy(&v, take(sizeof(T)), sizeof(T));
    return v;
  }
  template <typename T>
  std::vector<T> array(uint64_t max_count) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto count = value<uint64_t>();
    if (count > max_count) {
      throw BinaryFormatError("an array of " + std::to_string(count) + " entries (at most " +
                              std::to_string(max_count) + ")");
    }
    std::vector<T> values(count);
    if (count > 0) std::memcpy(values.data(), take(count * sizeof(T)), count * sizeof(T));
    return values;
  }
  std::string text(uint64_t max_bytes);
  /// Throws unless every byte was read.
  void expectEnd() const;

 private:
  const char* take(uint64_t bytes);
  std::string bytes_;
  size_t at_ = 0;
};

}  // namespace shufa::core
