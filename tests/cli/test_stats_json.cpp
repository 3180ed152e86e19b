// The CLI's own output formats (apps/motus), checked without running the CLI.
#include <gtest/gtest.h>

#include <string>

#include "apps/motus/stats_json.h"
#include "runtime/error.h"

using namespace motus;

TEST(StatsJson, HasTheDocumentedKeys) {
  PipelineStats st;
  st.latency = {120.5, 300.25, 410, 10};
  st.deadline_misses = 2;
  st.windows = 7;
  st.frames = 99;
  st.audio_dropped = 31;
  st.audio_nonfinite = 5;
  st.input_capacity = 8 * 16000;
  const std::string j = cli::stats_json(st);
  EXPECT_NE(j.find("\"latency_ms\""), std::string::npos);
  for (const char* k : {"\"p50\": 120.5", "\"p95\": 300.25", "\"max\": 410", "\"deadline_misses\": 2",
                        "\"windows\": 7", "\"frames\": 99", "\"dropped\": 31", "\"nonfinite\": 5",
                        "\"clipped\": 0", "\"capacity_seconds\": 8.0"})
    EXPECT_NE(j.find(k), std::string::npos) << k << "\n" << j;
  EXPECT_EQ(j.find("hold"), std::string::npos);
}

TEST(StatsJson, LiveKeysOnlyForALiveRun) {
  PipelineStats st;
  EXPECT_EQ(cli::stats_json(st).find("\"window_budget_ms\""), std::string::npos);
  st.playout_initial = 0.8;
  st.window_budget = 8.0 / 30.0;
  const std::string j = cli::stats_json(st);
  EXPECT_NE(j.find("\"window_budget_ms\": 266.6"), std::string::npos) << j;
  EXPECT_NE(j.find("\"initial\": 800.0"), std::string::npos) << j;
}

TEST(StatsJson, AnUnwritablePathIsAnInputErrorNamingIt) {
  try {
    cli::write_stats_json(PipelineStats{}, "/nonexistent/dir/s.json");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/s.json"), std::string::npos) << e.what();
  }
}
