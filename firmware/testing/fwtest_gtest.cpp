// SPDX-License-Identifier: Apache-2.0
// Runs every FWTEST case as a GoogleTest test on x86; figures noted by a case are printed and
// recorded as gtest properties.
#include <gtest/gtest.h>

#include <cstdio>

#include "fwtest.hpp"

namespace {

class GtestReporter final : public cdli::fwtest::Reporter {
 public:
  void failure(const char* file, int line, const char* expr, double a, double b) override {
    ADD_FAILURE_AT(file, line) << expr << " (values " << a << ", " << b << ")";
  }
  void note(const char* key, double value) override {
    std::printf("[ figure   ] %s = %.6g\n", key, value);
    testing::Test::RecordProperty(key, std::to_string(value));
  }
};

class FwCase : public testing::Test {
 public:
  explicit FwCase(cdli::fwtest::CaseFn fn) : fn_(fn) {}
  void TestBody() override {
    GtestReporter rep;
    cdli::fwtest::Context ctx{&rep, 0U};
    fn_(ctx);
  }

 private:
  cdli::fwtest::CaseFn fn_;
};

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  for (cdli::fwtest::Case* c = cdli::fwtest::registry(); c != nullptr; c = c->next) {
    const cdli::fwtest::CaseFn fn = c->fn;
    testing::RegisterTest(c->suite, c->name, nullptr, nullptr, __FILE__, __LINE__,
                          [fn]() -> testing::Test* { return new FwCase(fn); });
  }
  return RUN_ALL_TESTS();
}
