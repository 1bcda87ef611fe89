// SPDX-License-Identifier: Apache-2.0
// The bridge's flight recorder (cdli/bridge/recorder.hpp): a ring of the last N cycles, written
// oldest first; one name per column; the CLOCK_MONOTONIC stamps kept to the microsecond (a float
// would not hold them); recording a cycle allocates nothing.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "../control/common.hpp"
#include "alloc_counter.hpp"
#include "cdli/bridge/recorder.hpp"

using namespace cdli;

namespace {
using cdli::control::testing::machine;
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> v;
  std::stringstream ss(line);
  std::string c;
  while (std::getline(ss, c, ',')) v.push_back(c);
  return v;
}
}  // namespace

TEST(CycleRecorder, KeepsTheLastCyclesOldestFirstWithOneNamePerColumnAndAllocatesNothing) {
  // GIVEN a controller without buses (every reel unseen) and a recorder of 5 cycles
  control::MachineControllerConfig cfg;
  cfg.require_sensors = false;
  control::MachineController mc(machine(), {nullptr, nullptr, nullptr, nullptr}, cfg);
  bridge::CycleRecorder rec(5);
  ASSERT_EQ(bridge::CycleRecorder::column_names().size(), bridge::CycleRecorder::kCols);
  const std::array<const control::ReelLink*, 4> links{nullptr, nullptr, nullptr, nullptr};
  const double t0 = 72628.716840;  // an uptime's CLOCK_MONOTONIC, in seconds
  // WHEN 8 cycles are recorded
  long allocs = 0;
  for (int k = 0; k < 8; ++k) {
    const control::MachineOutputs& out = mc.step(t0 + 1e-3 * k, 1e-3, {nullptr, nullptr});
    cdli::testing::CountAllocations count;
    rec.record(t0 + 1e-3 * k, 1e-3, mc, out, links);
    allocs += count.count();
  }
  EXPECT_EQ(allocs, 0);
  // THEN the last 5 are kept, oldest first, and the file has a header and those rows
  ASSERT_EQ(rec.rows(), 5U);
  const std::string path = ::testing::TempDir() + "cdli-bridge-recorder-test.csv";
  ASSERT_EQ(rec.write_csv(path), "");
  std::ifstream f(path);
  std::string line;
  ASSERT_TRUE(std::getline(f, line));
  const std::vector<std::string> head = split(line);
  ASSERT_EQ(head.size(), bridge::CycleRecorder::kCols);
  EXPECT_EQ(head[0], "t_s");
  EXPECT_EQ(head[bridge::CycleRecorder::kCols - 1], "ok15");
  int rows = 0;
  while (std::getline(f, line)) {
    const std::vector<std::string> c = split(line);
    ASSERT_EQ(c.size(), bridge::CycleRecorder::kCols);
    // Cycle 3 is the oldest kept; its stamp survives to the microsecond.
    EXPECT_NEAR(std::stod(c[0]), t0 + 1e-3 * (3 + rows), 1e-6) << "row " << rows;
    EXPECT_NEAR(std::stod(c[1]), 1.0, 1e-6);  // dt_ms
    ++rows;
  }
  EXPECT_EQ(rows, 5);
  (void)std::remove(path.c_str());
}

TEST(CycleRecorder, AnUnwritablePathIsAClearErrorNotACrash) {
  bridge::CycleRecorder rec(2);
  const std::string err = rec.write_csv("/nonexistent-dir/recorder.csv");
  EXPECT_NE(err.find("cannot write the bridge recorder to /nonexistent-dir/recorder.csv"), std::string::npos) << err;
}

TEST(CycleRecorder, AfterTheFirstStopItRecordsItsTailThenFreezes) {
  control::MachineControllerConfig cfg;
  cfg.require_sensors = false;
  control::MachineController mc(machine(), {nullptr, nullptr, nullptr, nullptr}, cfg);
  bridge::CycleRecorder rec(10, 3);
  const std::array<const control::ReelLink*, 4> links{nullptr, nullptr, nullptr, nullptr};
  const control::MachineOutputs& out = mc.step(1.0, 1e-3, {nullptr, nullptr});
  for (int k = 0; k < 5; ++k) rec.record(1.0 + 1e-3 * k, 1e-3, mc, out, links);
  rec.stop();  // the first stop at cycle 5: cycles 5, 6, 7 are kept, then nothing
  for (int k = 5; k < 40; ++k) {
    rec.record(1.0 + 1e-3 * k, 1e-3, mc, out, links);
    rec.stop();  // repeated every stopped cycle: no effect
  }
  EXPECT_TRUE(rec.frozen());
  ASSERT_EQ(rec.rows(), 8U);
  const std::string path = ::testing::TempDir() + "cdli-bridge-recorder-freeze.csv";
  ASSERT_EQ(rec.write_csv(path), "");
  std::ifstream f(path);
  std::string line;
  std::vector<double> t;
  ASSERT_TRUE(std::getline(f, line));
  while (std::getline(f, line)) t.push_back(std::stod(split(line)[0]));
  ASSERT_EQ(t.size(), 8U);
  EXPECT_NEAR(t.front(), 1.000, 1e-9);
  EXPECT_NEAR(t.back(), 1.007, 1e-9);
  (void)std::remove(path.c_str());
}
