// SPDX-License-Identifier: Apache-2.0
#include "core/safety_monitor.hpp"
#include "fwtest.hpp"

using namespace cdli::fw;
using namespace cdli::protocol;

namespace {
constexpr float kPeriod_s = 0.0002F;  // 5 kHz

SafetyMonitor configured() {
  SafetyMonitor m;
  m.configure(SafetyParams{}, kPeriod_s);
  return m;
}

SafetyInputs nominal() {
  SafetyInputs in;
  in.energised = true;
  in.tension_N = 500.0F;
  in.command_N = 500.0F;
  // The current that holds 500 N statically: tau r / (Kt G eta).
  in.current_meas_A = 500.0F * 0.030F / (0.9F * 5.0F * 0.92F);
  in.current_cmd_A = in.current_meas_A;
  in.length_m = 2.0F;
  return in;
}

void run(SafetyMonitor& m, const SafetyInputs& in, int ticks) {
  for (int i = 0; i < ticks; ++i) (void)m.update(in);
}
}  // namespace

FWTEST(SafetyMonitor, NominalOperationLatchesNothing) {
  SafetyMonitor m = configured();
  run(m, nominal(), 10000);
  FW_EXPECT_EQ(m.active(), 0U);
}

FWTEST(SafetyMonitor, OneTickGlitchIsFilteredButAHeldConditionLatches) {
  SafetyMonitor m = configured();
  SafetyInputs in = nominal();
  run(m, in, 2000);
  SafetyInputs over = in;
  over.current_meas_A = 20.0F;
  run(m, over, 1);  // 0.2 ms: shorter than the 1 ms debounce
  run(m, in, 10);
  FW_EXPECT_EQ(m.active(), 0U);
  run(m, over, 5);  // 1 ms
  FW_EXPECT((m.active() & kFaultOverCurrent) != 0U);
  FW_EXPECT_EQ(m.first_fault(), static_cast<std::uint16_t>(kFaultOverCurrent));
  FW_EXPECT_EQ(static_cast<int>(m.first_reason()), static_cast<int>(FaultReason::kCurrent));
}

FWTEST(SafetyMonitor, FaultStaysLatchedAfterTheConditionGoesAway) {
  SafetyMonitor m = configured();
  SafetyInputs hot = nominal();
  hot.temperature_C = 90.0F;
  run(m, hot, 1000);
  FW_EXPECT((m.active() & kFaultOverTemperature) != 0U);
  run(m, nominal(), 1000);
  FW_EXPECT((m.active() & kFaultOverTemperature) != 0U);
}

FWTEST(SafetyMonitor, ClearIsRefusedWhileTheCausePersistsAndAcceptedAfter) {
  SafetyMonitor m = configured();
  SafetyInputs hot = nominal();
  hot.temperature_C = 90.0F;
  run(m, hot, 1000);
  FW_EXPECT(!m.clear(0U));
  FW_EXPECT(m.active() != 0U);
  run(m, nominal(), 1);
  FW_EXPECT(m.clear(0U));
  FW_EXPECT_EQ(m.active(), 0U);
  FW_EXPECT_EQ(m.first_fault(), 0U);
}

FWTEST(SafetyMonitor, ExternalCauseBlocksTheClear) {
  SafetyMonitor m = configured();
  m.latch(kFaultConfig, FaultReason::kConfig);
  FW_EXPECT(!m.clear(kFaultConfig));
  FW_EXPECT(m.clear(0U));
}

FWTEST(SafetyMonitor, CableCutByCollapseLatchesWithinTwoMilliseconds) {
  SafetyMonitor m = configured();
  SafetyInputs in = nominal();
  in.command_N = 800.0F;
  in.tension_N = 800.0F;
  run(m, in, 2000);
  in.tension_N = 5.0F;  // the cable went
  int ticks = 0;
  while ((m.active() & kFaultCableCut) == 0U && ticks < 1000) {
    (void)m.update(in);
    ++ticks;
  }
  FW_EXPECT((m.active() & kFaultCableCut) != 0U);
  FW_EXPECT_LE(static_cast<float>(ticks) * kPeriod_s, 0.002F);
  FW_NOTE("cut_detect_by_collapse_s", static_cast<float>(ticks) * kPeriod_s);
  FW_EXPECT_EQ(static_cast<int>(m.first_reason()), static_cast<int>(FaultReason::kCollapse));
}

FWTEST(SafetyMonitor, CableCutByDrumOverSpeed) {
  SafetyMonitor m = configured();
  SafetyInputs in = nominal();
  in.velocity_mps = 3.5F;
  run(m, in, 5);
  FW_EXPECT((m.active() & kFaultCableCut) != 0U);
  FW_EXPECT_EQ(static_cast<int>(m.first_reason()), static_cast<int>(FaultReason::kOverSpeed));
}

FWTEST(SafetyMonitor, InvalidSensorIsReportedAsSensorNotAsCutOrSlack) {
  SafetyMonitor m = configured();
  SafetyInputs in = nominal();
  run(m, in, 2000);
  in.tension_valid = false;  // at a rail / stuck / NaN, per the signal path
  in.tension_N = 0.0F;
  run(m, in, 200);
  FW_EXPECT((m.active() & kFaultTensionSensor) != 0U);
  FW_EXPECT_EQ(m.active() & (kFaultCableCut | kFaultTensionLow), 0U);
}

FWTEST(SafetyMonitor, NanInputsAreASensorFault) {
  SafetyMonitor m = configured();
  SafetyInputs in = nominal();
  volatile float zero = 0.0F;
  in.tension_N = zero / zero;
  run(m, in, 10);
  FW_EXPECT((m.active() & kFaultTensionSensor) != 0U);
}

FWTEST(SafetyMonitor, TensionLowIsSupervisedOnlyAfterTheSettleTime) {
  SafetyMonitor m = configured();
  SafetyInputs in = nominal();
  in.command_N = 30.0F;
  in.tension_N = 0.0F;  // just armed, the cable is not yet taut
  in.current_meas_A = 0.0F;
  run(m, in, 900);  // 180 ms < 200 ms settle
  FW_EXPECT_EQ(m.active() & kFaultTensionLow, 0U);
  run(m, in, 300);
  FW_EXPECT((m.active() & kFaultTensionLow) != 0U);
}

FWTEST(SafetyMonitor, TensionInconsistentWithCurrent) {
  SafetyMonitor m = configured();
  SafetyInputs in = nominal();
  in.current_meas_A = 10.0F;  // ~1400 N worth of current, 500 N measured: a slipping sensor
  run(m, in, 2000);
  FW_EXPECT((m.active() & kFaultTensionCurrent) != 0U);
}

FWTEST(SafetyMonitor, EncoderJumpLatchesAtOnce) {
  SafetyMonitor m = configured();
  SafetyInputs in = nominal();
  in.encoder_jump = true;
  (void)m.update(in);
  FW_EXPECT((m.active() & kFaultEncoder) != 0U);
}
