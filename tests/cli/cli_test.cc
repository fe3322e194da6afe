// The `sextant` command line as a user runs it: exit codes, messages, files.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "sextant/testing/data.h"

namespace {

struct CommandResult {
  int exit_code;
  std::string output;  // stdout and stderr
};

CommandResult Sextant(const std::string& args) {
  const std::string command = std::string(SEXTANT_CLI) + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return {-1, "popen failed"};
  std::string output;
  std::array<char, 4096> buffer;
  while (std::size_t n = std::fread(buffer.data(), 1, buffer.size(), pipe))
    output.append(buffer.data(), n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

std::filesystem::path Quarter() {
  return sextant::testing::DataDir() / "strecha_fountain_P11_quarter";
}

TEST(CliTest, HelpAndVersionExitZero) {
  EXPECT_EQ(Sextant("--help").exit_code, 0);
  EXPECT_EQ(Sextant("map build --help").exit_code, 0);
  const CommandResult version = Sextant("--version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_NE(version.output.find("sextant 0."), std::string::npos) << version.output;
}

TEST(CliTest, UsageErrorsExitTwo) {
  EXPECT_EQ(Sextant("").exit_code, 2);
  EXPECT_EQ(Sextant("frobnicate").exit_code, 2);
  EXPECT_EQ(Sextant("map build --sfm x").exit_code, 2);  // --images and --out missing
  EXPECT_EQ(Sextant("map build --sfm x --images y --out z --th-v seven").exit_code, 2);
  EXPECT_EQ(Sextant("--log-level loud map info x").exit_code, 2);
}

TEST(CliTest, BuildInfoAndExportOnTheQuarterFountain) {
  sextant::testing::ScratchDir dir;
  const std::filesystem::path scene = Quarter();
  ASSERT_FALSE(scene.empty());
  const CommandResult build = Sextant(
      "map build --no-progress --sfm " + (scene / "colmap/train_split/sparse_bin").string() +
      " --images " + (scene / "images").string() + " --out " + (dir / "q.smap").string() +
      " --report " + (dir / "report").string());
  ASSERT_EQ(build.exit_code, 0) << build.output;
  for (const char* file :
       {"fig3_n_i1.png", "fig3_n_i1.svg", "fig3_n_i1.json", "fig4_n_i2.png",
        "fig6_per_image_th_d_5.png", "fig6_per_image_th_d_0.5.svg", "summary.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "report" / file)) << file;
  }

  const CommandResult info = Sextant("map info --json " + (dir / "q.smap").string());
  ASSERT_EQ(info.exit_code, 0) << info.output;
  const nlohmann::json j = nlohmann::json::parse(info.output);
  ASSERT_TRUE(j["keypoints"].is_number_integer());
  ASSERT_TRUE(j["points_in"].is_number_integer());
  EXPECT_GT(j["keypoints"].get<int>(), 300);
  EXPECT_EQ(j["points_in"].get<int>(), 4457);
  const nlohmann::json summary =
      nlohmann::json::parse(std::ifstream(dir / "report" / "summary.json"));
  EXPECT_EQ(summary["points_in"], j["points_in"]);

  const CommandResult exported =
      Sextant("map export " + (dir / "q.smap").string() + " --ply " + (dir / "q.ply").string() +
              " --sfm " + (scene / "colmap/train_split/sparse_bin").string());
  ASSERT_EQ(exported.exit_code, 0) << exported.output;
  std::ifstream ply(dir / "q.ply");
  std::string magic;
  ply >> magic;
  EXPECT_EQ(magic, "ply");
}

TEST(CliTest, BadInputExitsOneWithAMessageAndWritesNothing) {
  sextant::testing::ScratchDir dir;
  const std::filesystem::path scene = Quarter();
  ASSERT_FALSE(scene.empty());
  // A model folder that does not exist.
  CommandResult r = Sextant("map build --sfm " + (dir / "nope").string() + " --images " +
                            (scene / "images").string() + " --out " + (dir / "m.smap").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("nope"), std::string::npos) << r.output;
  // Images missing on disk.
  r = Sextant("map build --sfm " + (scene / "colmap/train_split/sparse_bin").string() +
              " --images " + dir.path().string() + " --out " + (dir / "m.smap").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("0000.jpg"), std::string::npos) << r.output;
  // An image named in --exclude-images that the model does not have.
  r = Sextant("map build --sfm " + (scene / "colmap/train_split/sparse_bin").string() +
              " --images " + (scene / "images").string() + " --out " + (dir / "m.smap").string() +
              " --exclude-images 0042.jpg");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("0042.jpg"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "m.smap"));
  // A corrupt map.
  std::ofstream(dir / "junk.smap") << "SXTMAP\r\n this is not a map at all, just text";
  r = Sextant("map info " + (dir / "junk.smap").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("junk.smap"), std::string::npos) << r.output;
  // The only file left is the junk map: no temporaries.
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1);
}

}  // namespace
