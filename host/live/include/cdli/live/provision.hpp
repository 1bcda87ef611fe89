// SPDX-License-Identifier: Apache-2.0
#pragma once
// The factory flash of a cdli-reel's parameter file for this machine, as the lockstep SIL fills
// its cores' flash: the tension-loop gains derived for the Linux board's loop rate (1 kHz), the
// machine's tau_min/tau_max, pretension at tau_min. (`cdli-reel --provision` writes
// fw::ReelParams{}, whose gains are derived for the MCU's 5 kHz: on a 1 kHz board they make the
// pretension of the machine's stiff cables ring between 0 and ~600 N and trip the cable-cut and
// encoder-jump checks, seen in the first live runs.)
#include <cstdint>
#include <string>

#include "cdli/mechanics/geometry.hpp"

namespace cdli::live {

// Writes the parameter block (with its CRC, through fw::ParamStore) into `path` (created), with
// the gains for a board running every control_period_us (0: the Linux board's default).
// Empty string on success, else what failed.
[[nodiscard]] std::string provision_reel_params(const std::string& path, const mech::Machine& machine,
                                                std::uint32_t control_period_us = 0U);

}  // namespace cdli::live
