// Files the server tests read: any file whole, and the bundled sample 永.
#pragma once

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace shufa::server::test_support {

inline std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline const std::string kYongPng =
    readFile(std::string(SHUFA_SOURCE_DIR) + "/assets/samples/yong.png");

}  // namespace shufa::server::test_support
