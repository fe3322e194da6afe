#include "sextant/core/atomic_file.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

int CountEntries(const std::filesystem::path& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++n;
  return n;
}

TEST(AtomicFileTest, WritesTheWholeFile) {
  testing::ScratchDir dir;
  WriteFileAtomically(dir / "out.bin", [](std::ostream& out) { out << "hello"; });
  EXPECT_EQ(testing::ReadFile(dir / "out.bin"), "hello");
  EXPECT_EQ(CountEntries(dir.path()), 1);
}

TEST(AtomicFileTest, AFailingWriterLeavesTheOldFileAndNoTemporary) {
  testing::ScratchDir dir;
  WriteFileAtomically(dir / "out.bin", [](std::ostream& out) { out << "old"; });
  EXPECT_THROW(WriteFileAtomically(dir / "out.bin",
                                   [](std::ostream& out) {
                                     out << "partial";
                                     throw std::runtime_error("boom");
                                   }),
               std::runtime_error);
  EXPECT_EQ(testing::ReadFile(dir / "out.bin"), "old");
  EXPECT_EQ(CountEntries(dir.path()), 1);
}

TEST(AtomicFileTest, AMissingFolderIsAnIoErrorNamingThePath) {
  testing::ScratchDir dir;
  try {
    WriteFileAtomically(dir / "missing" / "out.bin", [](std::ostream& out) { out << "x"; });
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace sextant
