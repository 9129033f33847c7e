// Binary model files: magic, byte-order mark, values.
#include "core/binary_file.hpp"

#include <fstream>
#include <system_error>

namespace shufa::core {
namespace {

constexpr uint32_t kByteOrderMark = 0x01020304;

}  // namespace

BinaryWriter::BinaryWriter(const std::string& magic) {
  text(magic);
  value(kByteOrderMark);
}

void BinaryWriter::raw(const void* data, size_t bytes) {
  bytes_.append(static_cast<const char*>(data), bytes);
}

void BinaryWriter::text(const std::string& s) {
  value<uint64_t>(s.size());
  raw(s.data(), s.size());
}

void BinaryWriter::save(const std::filesystem::path& file) const {
  const std::filesystem::path temporary = file.string() + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out.write(bytes_.data(), static_cast<std::streamsize>(bytes_.size()));
    if (!out.flush()) throw BinaryFormatError("cannot write " + temporary.string());
  }
  std::error_code error;
  std::filesystem::rename(temporary, file, error);
  if (error) throw BinaryFormatError("cannot write " + file.string() + ": " + error.message());
}

bool hasMagic(const std::filesystem::path& file, const std::string& magic) {
  std::ifstream in(file, std::ios::binary);
  uint64_t size = 0;
  if (!in.read(reinterpret_cast<char*>(&size), sizeof size) || size != magic.size()) return false;
  std::string found(magic.size(), '\0');
  return in.read(found.data(), static_cast<std::streamsize>(found.size())) && found == magic;
}

BinaryReader::BinaryReader(const std::filesystem::path& file, const std::string& magic) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  const std::streamoff file_size = in ? static_cast<std::streamoff>(in.tellg()) : -1;
  if (file_size < 0) throw BinaryFormatError("cannot be read");
  bytes_.resize(static_cast<size_t>(file_size));
  in.seekg(0);
  if (!in.read(bytes_.data(), file_size)) throw BinaryFormatError("cannot be read");
  const auto size = bytes_.size() >= sizeof(uint64_t) ? value<uint64_t>() : 0;
  if (size != magic.size() || std::string(take(size), size) != magic) {
    throw BinaryFormatError("not a " + magic + " file");
  }
  if (value<uint32_t>() != kByteOrderMark) {
    throw BinaryFormatError("written on a machine of another byte order");
  }
}

const char* BinaryReader::take(uint64_t bytes) {
  if (bytes > bytes_.size() - at_) throw BinaryFormatError("cut short");
  const char* at = bytes_.data() + at_;
  at_ += bytes;
  return at;
}

std::string BinaryReader::text(uint64_t max_bytes) {
  const auto size = value<uint64_t>();
  if (size > max_bytes) throw BinaryFormatError("a text longer than " + std::to_string(max_bytes));
  return std::string(take(size), size);
}

void BinaryReader::expectEnd() const {
  if (at_ != bytes_.size()) {
    throw BinaryFormatError(std::to_string(bytes_.size() - at_) + " bytes after the end");
  }
}

}  // namespace shufa::core
