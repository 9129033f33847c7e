// The binary model files: what is written reads back, and what is damaged is refused.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "core/binary_file.hpp"

namespace shufa::core {
namespace {

namespace fs = std::filesystem;

std::string bytesOf(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class BinaryFile : public ::testing::Test {
 protected:
  void TearDown() override { fs::remove(path_); }
  const fs::path path_ = fs::temp_directory_path() / "shufa_binary_file_test.bin";
};

TEST_F(BinaryFile, ReadsBackWhatWasWritten) {
  BinaryWriter out("shufa-test");
  out.value<int32_t>(-7);
  out.value<double>(0.1);
  out.text("横折钩");
  out.array(std::vector<float>{1.5f, -2.25f, 3e30f});
  out.array(std::vector<int64_t>{});
  out.save(path_);
  EXPECT_TRUE(hasMagic(path_, "shufa-test"));
  EXPECT_FALSE(hasMagic(path_, "shufa-other"));
  EXPECT_FALSE(hasMagic(path_, "shufa-tes"));
  BinaryReader in(path_, "shufa-test");
  EXPECT_EQ(in.value<int32_t>(), -7);
  EXPECT_EQ(in.value<double>(), 0.1);
  EXPECT_EQ(in.text(100), "横折钩");
  EXPECT_EQ(in.array<float>(3), (std::vector<float>{1.5f, -2.25f, 3e30f}));
  EXPECT_TRUE(in.array<int64_t>(0).empty());
  in.expectEnd();
  EXPECT_FALSE(fs::exists(path_.string() + ".tmp"));
}

TEST_F(BinaryFile, RefusesCutForeignAndOverlongFiles) {
  BinaryWriter out("shufa-test");
  out.array(std::vector<int32_t>{1, 2, 3, 4});
  out.save(path_);
  const std::string whole = bytesOf(path_);
  EXPECT_THROW(BinaryReader(path_, "shufa-else"), BinaryFormatError);
  {
    BinaryReader in(path_, "shufa-test");
    EXPECT_THROW(in.array<int32_t>(3), BinaryFormatError);  // longer than allowed
  }
  {
    BinaryReader in(path_, "shufa-test");
    EXPECT_THROW(in.expectEnd(), BinaryFormatError);  // bytes left unread
  }
  for (size_t keep = 0; keep < whole.size(); keep += 3) {
    std::ofstream(path_, std::ios::binary | std::ios::trunc) << whole.substr(0, keep);
    EXPECT_THROW(
        {
          BinaryReader in(path_, "shufa-test");
          in.array<int32_t>(4);
        },
        BinaryFormatError)
        << keep;
  }
  // The byte-order mark follows the magic: swapped, the file is of another machine.
  std::string swapped = whole;
  const size_t mark = sizeof(uint64_t) + std::string("shufa-test").size();
  std::swap(swapped[mark], swapped[mark + 3]);
  std::swap(swapped[mark + 1], swapped[mark + 2]);
  std::ofstream(path_, std::ios::binary | std::ios::trunc) << swapped;
  try {
    BinaryReader in(path_, "shufa-test");
    ADD_FAILURE() << "a swapped byte-order mark was accepted";
  } catch (const BinaryFormatError& error) {
    EXPECT_NE(std::string(error.what()).find("byte order"), std::string::npos) << error.what();
  }
  EXPECT_THROW(BinaryReader("/no/such/file.bin", "shufa-test"), BinaryFormatError);
}

}  // namespace
}  // namespace shufa::core
