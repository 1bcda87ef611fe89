// SPDX-License-Identifier: Apache-2.0
#include "core/self_test.hpp"
#include "fake_hal.hpp"
#include "fwtest.hpp"

using namespace cdli::fw;
using namespace cdli::fwtest;

namespace {
struct Rig : FakeBoard {
  Rig() : FakeBoard(hal::BoardFacts{"fake", 200U, 0.05F, 3U, 600U, false, 12U, 1.0F}) {}
  SensorSample zero{true, 20U, 10.0F};
};
}  // namespace

FWTEST(SelfTest, HealthyBoardPassesEveryCheck) {
  Rig r;
  const SelfTestReport rep = run_self_test(r.hal, SelfTestLimits{}, true, r.zero);
  FW_EXPECT(rep.all_passed());
  FW_EXPECT(!rep.fatal());
  FW_EXPECT((rep.passed_mask & (1U << kCheckCanLoopback)) == 0U);  // not supported: not claimed
}

FWTEST(SelfTest, SensorAtARailIsFatal) {
  Rig r;
  const SensorSample rail{true, 4095U, 3000.0F};
  const SelfTestReport rep = run_self_test(r.hal, SelfTestLimits{}, true, rail);
  FW_EXPECT(rep.fatal());
  FW_EXPECT_EQ(rep.first_failure, static_cast<std::uint8_t>(kCheckTensionSensor));
  FW_EXPECT_EQ(rep.detail, 4095);
}

FWTEST(SelfTest, MissingEncoderAndDriverFaultAreFatal) {
  Rig r;
  r.enc.ok = false;
  r.motor.fault_pin = true;
  const SelfTestReport rep = run_self_test(r.hal, SelfTestLimits{}, true, r.zero);
  FW_EXPECT(rep.fatal());
  FW_EXPECT((rep.failed_mask & (1U << kCheckEncoder)) != 0U);
  FW_EXPECT((rep.failed_mask & (1U << kCheckDriver)) != 0U);
}

FWTEST(SelfTest, BadConfigIsReportedButNotFatal) {
  Rig r;
  const SelfTestReport rep = run_self_test(r.hal, SelfTestLimits{}, false, r.zero);
  FW_EXPECT(!rep.fatal());
  FW_EXPECT(!rep.config_ok());
}

FWTEST(SelfTest, WatchdogResetIsReportedNotFatal) {
  Rig r;
  r.reset.why = hal::ResetCause::kWatchdog;
  const SelfTestReport rep = run_self_test(r.hal, SelfTestLimits{}, true, r.zero);
  FW_EXPECT(!rep.fatal());
  FW_EXPECT((rep.failed_mask & (1U << kCheckResetCause)) != 0U);
}

FWTEST(SelfTest, LowBusVoltageIsFatalAndGivesTheVoltage) {
  Rig r;
  r.motor.bus_V = 48.0F;
  const SelfTestReport rep = run_self_test(r.hal, SelfTestLimits{}, true, r.zero);
  FW_EXPECT(rep.fatal());
  FW_EXPECT_EQ(rep.detail, 48);
}
