// SPDX-License-Identifier: Apache-2.0
#pragma once
// A thin, freestanding test layer for the firmware core: the same cases run under GoogleTest on
// x86 (fwtest_gtest.cpp registers each case as a gtest test) and under a freestanding runner on
// Cortex-M4 in QEMU (the firmware-target issue). No heap, no exceptions, no I/O of its own:
// results go to a Reporter the runner provides.
//
//   FWTEST(Suite, CaseName) {
//     FW_EXPECT(x > 0);
//     FW_EXPECT_NEAR(y, 1.0, 1e-6);
//     FW_ASSERT(ok);          // returns from the case on failure
//   }

#include <cstdint>

namespace cdli::fwtest {

class Reporter {
 public:
  virtual void failure(const char* file, int line, const char* expr, double a, double b) = 0;
  virtual void note(const char* key, double value) = 0;  // a measured figure, printed by the runner

 protected:
  ~Reporter() = default;
};

struct Context {
  Reporter* reporter{nullptr};
  std::uint32_t failures{0U};
};

using CaseFn = void (*)(Context&);

struct Case {
  const char* suite;
  const char* name;
  CaseFn fn;
  Case* next;
};

// Intrusive list of every case, built by static constructors before main (no allocation).
inline Case*& registry() {
  static Case* head = nullptr;
  return head;
}

struct Registrar {
  Registrar(Case& c) {  // NOLINT(google-explicit-constructor): used only by FWTEST
    c.next = registry();
    registry() = &c;
  }
};

inline void fail(Context& ctx, const char* file, int line, const char* expr, double a, double b) {
  ++ctx.failures;
  if (ctx.reporter != nullptr) {
    ctx.reporter->failure(file, line, expr, a, b);
  }
}

inline void note(Context& ctx, const char* key, double value) {
  if (ctx.reporter != nullptr) {
    ctx.reporter->note(key, value);
  }
}

inline double fw_abs(double x) {
  return (x < 0.0) ? -x : x;
}

}  // namespace cdli::fwtest

#define FWTEST(suite, name)                                                                                   \
  static void fwtest_##suite##_##name(::cdli::fwtest::Context& fw_ctx);                                       \
  static ::cdli::fwtest::Case fwtest_case_##suite##_##name{#suite, #name, &fwtest_##suite##_##name, nullptr}; \
  static const ::cdli::fwtest::Registrar fwtest_reg_##suite##_##name{fwtest_case_##suite##_##name};           \
  static void fwtest_##suite##_##name(::cdli::fwtest::Context& fw_ctx)

#define FW_EXPECT(cond)                                                  \
  do {                                                                   \
    if (!(cond)) {                                                       \
      ::cdli::fwtest::fail(fw_ctx, __FILE__, __LINE__, #cond, 0.0, 0.0); \
    }                                                                    \
  } while (false)

#define FW_ASSERT(cond)                                                  \
  do {                                                                   \
    if (!(cond)) {                                                       \
      ::cdli::fwtest::fail(fw_ctx, __FILE__, __LINE__, #cond, 0.0, 0.0); \
      return;                                                            \
    }                                                                    \
  } while (false)

#define FW_EXPECT_EQ(a, b)                                                                      \
  do {                                                                                          \
    const auto fw_a = (a);                                                                      \
    const auto fw_b = (b);                                                                      \
    if (!(fw_a == fw_b)) {                                                                      \
      ::cdli::fwtest::fail(fw_ctx, __FILE__, __LINE__, #a " == " #b, static_cast<double>(fw_a), \
                           static_cast<double>(fw_b));                                          \
    }                                                                                           \
  } while (false)

#define FW_EXPECT_NEAR(a, b, tol)                                                                 \
  do {                                                                                            \
    const double fw_a = static_cast<double>(a);                                                   \
    const double fw_b = static_cast<double>(b);                                                   \
    if (!(::cdli::fwtest::fw_abs(fw_a - fw_b) <= static_cast<double>(tol))) {                     \
      ::cdli::fwtest::fail(fw_ctx, __FILE__, __LINE__, #a " ~= " #b " within " #tol, fw_a, fw_b); \
    }                                                                                             \
  } while (false)

#define FW_EXPECT_LE(a, b)                                                        \
  do {                                                                            \
    const double fw_a = static_cast<double>(a);                                   \
    const double fw_b = static_cast<double>(b);                                   \
    if (!(fw_a <= fw_b)) {                                                        \
      ::cdli::fwtest::fail(fw_ctx, __FILE__, __LINE__, #a " <= " #b, fw_a, fw_b); \
    }                                                                             \
  } while (false)

#define FW_NOTE(key, value) ::cdli::fwtest::note(fw_ctx, key, static_cast<double>(value))
