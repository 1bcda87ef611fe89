// SPDX-License-Identifier: Apache-2.0
// The freestanding FWTEST runner for Cortex-M4: runs every case registered from
// tests/firmware/*.cpp (the same sources the x86 GoogleTest runner uses), prints each case, its
// failures and its figures over semihosting, then the painted-stack high-water mark, and exits
// with the number of failed cases (0 = all passed) through SYS_EXIT_EXTENDED.
#include <cstdint>

#include "fwtest.hpp"
#include "runtime.hpp"
#include "semihosting.hpp"

namespace {

namespace sh = cdli::board::qemu_m4;

class SemihostReporter final : public cdli::fwtest::Reporter {
 public:
  void failure(const char* file, int line, const char* expr, double a, double b) override {
    sh::write(file);
    sh::write(":");
    sh::write_u32(static_cast<std::uint32_t>(line));
    sh::write(": failure: ");
    sh::write(expr);
    sh::write(" (values ");
    sh::write_double(a);
    sh::write(", ");
    sh::write_double(b);
    sh::write(")\n");
  }
  void note(const char* key, double value) override {
    sh::write("[ figure   ] ");
    sh::write(key);
    sh::write(" = ");
    sh::write_double(value);
    sh::write("\n");
  }
};

constexpr std::uint32_t kMaxCases = 512U;

}  // namespace

int main() {
  // The registry is built by static constructors, newest first: run it in declaration order.
  cdli::fwtest::Case* order[kMaxCases];
  std::uint32_t n = 0U;
  for (cdli::fwtest::Case* c = cdli::fwtest::registry(); (c != nullptr) && (n < kMaxCases); c = c->next) {
    order[n++] = c;
  }
  SemihostReporter rep;
  std::uint32_t failed = 0U;
  const std::uint32_t start_cs = sh::clock_cs();
  sh::write("[==========] ");
  sh::write_u32(n);
  sh::write(" firmware cases on Cortex-M4F (qemu mps2-an386)\n");
  for (std::uint32_t i = n; i > 0U; --i) {
    const cdli::fwtest::Case& c = *order[i - 1U];
    sh::write("[ RUN      ] ");
    sh::write(c.suite);
    sh::write(".");
    sh::write(c.name);
    sh::write("\n");
    cdli::fwtest::Context ctx{&rep, 0U};
    const std::uint32_t t0 = sh::clock_cs();
    c.fn(ctx);
    const std::uint32_t took_cs = sh::clock_cs() - t0;
    sh::write((ctx.failures == 0U) ? "[       OK ] " : "[  FAILED  ] ");
    sh::write(c.suite);
    sh::write(".");
    sh::write(c.name);
    sh::write(" (");
    sh::write_u32(took_cs * 10U);
    sh::write(" ms host)\n");
    if (ctx.failures != 0U) {
      ++failed;
    }
  }
  sh::write("[==========] ");
  sh::write_u32(n);
  sh::write(" cases ran, ");
  sh::write_u32(n - failed);
  sh::write(" passed, ");
  sh::write_u32(failed);
  sh::write(" failed (");
  sh::write_u32((sh::clock_cs() - start_cs) * 10U);
  sh::write(" ms host)\n");
  sh::write("[ stack    ] high-water ");
  sh::write_u32(cdli::board::cortex_m4::stack_high_water());
  sh::write(" of ");
  sh::write_u32(cdli::board::cortex_m4::stack_size());
  sh::write(" bytes\n");
  return static_cast<int>((failed > 255U) ? 255U : failed);
}
