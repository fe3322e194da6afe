#include "sextant/core/file_bytes.h"

#include <gtest/gtest.h>

#include <fstream>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

TEST(FileBytesTest, ReadsEveryByte) {
  testing::ScratchDir dir;
  std::string written(300000, '\0');
  for (std::size_t i = 0; i < written.size(); ++i) written[i] = static_cast<char>(i * 31 % 251);
  std::ofstream(dir / "a.bin", std::ios::binary) << written;
  EXPECT_EQ(FileBytes::Read(dir / "a.bin").view(), written);
  std::ofstream(dir / "empty.bin", std::ios::binary).flush();
  EXPECT_EQ(FileBytes::Read(dir / "empty.bin").size(), 0u);
}

TEST(FileBytesTest, NamesTheFileItCannotRead) {
  testing::ScratchDir dir;
  for (const std::filesystem::path& bad : {dir / "missing.bin", dir.path()}) {
    try {
      FileBytes::Read(bad);
      ADD_FAILURE() << "no error for " << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace sextant
