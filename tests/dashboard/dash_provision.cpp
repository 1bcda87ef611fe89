// SPDX-License-Identifier: Apache-2.0
// The factory flash of one cdli-reel parameter file for this machine on the Linux board (the
// live system's provisioning: gains for the board's 1 kHz loop, the machine's tau_min/tau_max),
// for the dashboard's browser test. `cdli-reel --provision` writes the MCU's 5 kHz gains, which
// make a 1 kHz reel's pretension ring and trip its cable-cut check.
//   dash-provision CONFIG.yaml PARAMS.nvm...
#include <cstdio>
#include <string>

#include "cdli/live/provision.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: dash-provision CONFIG.yaml PARAMS.nvm...\n");
    return 2;
  }
  cdli::mech::Machine machine;
  const std::string err = cdli::mech::load_machine_file(argv[1], machine);
  if (!err.empty()) {
    std::fprintf(stderr, "dash-provision: %s\n", err.c_str());
    return 1;
  }
  for (int i = 2; i < argc; ++i) {
    const std::string e = cdli::live::provision_reel_params(argv[i], machine);
    if (!e.empty()) {
      std::fprintf(stderr, "dash-provision: %s\n", e.c_str());
      return 1;
    }
  }
  return 0;
}
