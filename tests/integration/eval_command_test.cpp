// `campos eval mot` on the TUD-Campus fixture: the JSON keys and values, frame ranges, errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/support/campos_process.hpp"
#include "tests/support/test_paths.hpp"

namespace campos::testing {
namespace {

using ::testing::HasSubstr;

const std::string kMetricsData = TestDataDir() + "/metrics/";

TEST(EvalCommand, PrintsEveryMetricAsJson) {
  RunResult r = RunCampos(
      {"eval", "mot", "--gt", kMetricsData + "gt.txt", "--pred", kMetricsData + "test.txt"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  for (const char* key :
       {"mota", "motp", "idf1", "idp", "idr", "recall", "precision", "num_false_positives",
        "num_misses", "num_switches", "num_fragmentations", "mostly_tracked", "partially_tracked",
        "mostly_lost", "hota", "deta", "assa", "loca"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_NEAR(j["mota"].get<double>(), 0.526462, 1e-3);
  EXPECT_NEAR(j["hota"].get<double>(), 0.391397, 1e-3);
  EXPECT_EQ(j["num_switches"], 7);
}

TEST(EvalCommand, FramesAndThresholdChangeTheScore) {
  RunResult all = RunCampos(
      {"eval", "mot", "--gt", kMetricsData + "gt.txt", "--pred", kMetricsData + "test.txt"});
  RunResult part = RunCampos({"eval", "mot", "--gt", kMetricsData + "gt.txt", "--pred",
                              kMetricsData + "test.txt", "--frames", "1-30", "--iou", "0.3"});
  ASSERT_EQ(part.exit_code, 0) << part.output;
  nlohmann::json a = nlohmann::json::parse(all.output);
  nlohmann::json p = nlohmann::json::parse(part.output);
  EXPECT_LT(p["num_objects"].get<long>(), a["num_objects"].get<long>());
  EXPECT_GT(p["num_objects"].get<long>(), 0);
}

TEST(EvalCommand, RefusesBadInput) {
  RunResult missing =
      RunCampos({"eval", "mot", "--gt", "/no/such.txt", "--pred", kMetricsData + "test.txt"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("cannot read"));
  RunResult malformed = RunCampos(
      {"eval", "mot", "--gt", kMetricsData + "SOURCE.md", "--pred", kMetricsData + "test.txt"});
  EXPECT_EQ(malformed.exit_code, 1);
  EXPECT_THAT(malformed.output, HasSubstr("line 1"));
  EXPECT_EQ(RunCampos({"eval", "mot", "--gt", kMetricsData + "gt.txt"}).exit_code, 2);
  EXPECT_EQ(RunCampos({"eval", "mot", "--gt", "a", "--pred", "b", "--iou", "2"}).exit_code, 2);
  EXPECT_EQ(RunCampos({"eval", "mot", "--gt", "a", "--pred", "b", "--frames", "9-3"}).exit_code, 2);
  EXPECT_EQ(RunCampos({"eval", "tracks"}).exit_code, 2);
  RunResult help = RunCampos({"eval", "mot", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.output, HasSubstr("mean 1 - IoU"));
}

}  // namespace
}  // namespace campos::testing
