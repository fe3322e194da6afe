#include "sextant/experiment/paper_experiment.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

using ::testing::HasSubstr;

std::string CheckError(const PaperExperimentOptions& options) {
  try {
    options.Check();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(PaperExperimentOptionsTest, CheckNamesTheField) {
  PaperExperimentOptions options;
  EXPECT_EQ(CheckError(options), "");
  options.repeats = 0;
  EXPECT_THAT(CheckError(options), HasSubstr("repeats"));
  options.repeats = 3;
  options.th_v_sweep.clear();
  options.th_d_sweep.clear();
  EXPECT_THAT(CheckError(options), HasSubstr("nothing to sweep"));
}

// The experiment end to end on the quarter fountain, one setting per sweep and two estimates
// per query: every file it promises, and poses as good as the map allows.
TEST(PaperExperimentTest, WritesTheTableResultsPlotsAndOverlays) {
  const std::filesystem::path data = testing::DataDir();
  ASSERT_FALSE(data.empty());
  const std::filesystem::path scene = data / "strecha_fountain_P11_quarter";
  testing::ScratchDir out;
  PaperExperimentOptions options;
  options.repeats = 2;
  options.th_v_sweep = {4};
  options.th_d_sweep = {5};
  options.show_progress = false;
  const std::string table = RunPaperExperiment(scene, out.path(), options);
  EXPECT_THAT(table, HasSubstr("| th_v | 4 |"));
  EXPECT_THAT(table, HasSubstr("| th_d | 5 |"));

  std::ifstream in(out / "results.json");
  ASSERT_TRUE(in) << "no results.json";
  const nlohmann::json results = nlohmann::json::parse(in);
  EXPECT_EQ(results.at("repeats"), 2);
  // One row per swept value, and the map builder's defaults for comparison.
  ASSERT_EQ(results.at("results").size(), 3u);
  EXPECT_EQ(results.at("results").at(2).at("sweep"), "defaults");
  // The split of the 11 images: every fourth from the third is a query (3 of them).
  for (const nlohmann::json& setting : results.at("results")) {
    EXPECT_EQ(setting.at("queries").size(), 3u) << setting.at("sweep");
  }
  // th_v 0 keeps every point the distance rule allows, and the defaults are tuned: each query is
  // found with either, to a small angle.
  ASSERT_EQ(results.at("results").at(1).at("sweep"), "th_d");
  for (const int row : {1, 2}) {
    const nlohmann::json& setting = results.at("results").at(row);
    EXPECT_GT(setting.at("keypoints").get<int>(), 1000) << setting.at("sweep");
    for (const nlohmann::json& query : setting.at("queries")) {
      EXPECT_EQ(query.at("registered"), 2) << query.at("query");
      EXPECT_LT(query.at("rotation_rad_mean").get<double>(), 0.01) << query.at("query");
      EXPECT_LT(query.at("translation_rel_mean").get<double>(), 0.05) << query.at("query");
    }
  }

  EXPECT_TRUE(std::filesystem::exists(out / "table.md"));
  for (const char* panel : {"fig8a_rotation_th_v", "fig8b_rotation_th_d", "fig8c_translation_th_v",
                            "fig8d_translation_th_d"}) {
    for (const char* extension : {".png", ".svg", ".json"}) {
      EXPECT_TRUE(std::filesystem::exists(out / (std::string(panel) + extension)))
          << panel << extension;
    }
  }
  int overlays = 0;
  for (const auto& entry : std::filesystem::directory_iterator(out.path())) {
    overlays += entry.path().filename().string().starts_with("fig9_");
  }
  EXPECT_EQ(overlays, 3);
}

TEST(PaperExperimentTest, AMissingDataSetNamesTheFileAndWritesNothing) {
  testing::ScratchDir dataset, out;
  PaperExperimentOptions options;
  options.show_progress = false;
  try {
    RunPaperExperiment(dataset.path(), out.path(), options);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("cameras_w2c.txt"));
  }
  EXPECT_TRUE(std::filesystem::is_empty(out.path()));
}

}  // namespace
}  // namespace sextant
