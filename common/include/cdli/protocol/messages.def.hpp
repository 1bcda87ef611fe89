// SPDX-License-Identifier: Apache-2.0
// THE single source of truth for cdli's CAN FD message set. Everything else — the C++ codecs
// (protocol.hpp), docs/protocol.md, docs/cdli.dbc and the bus-load figures — is derived from
// these two X-macro tables; tests check that the committed docs match what they derive.
//
// CDLI_MESSAGES(M):
//   M(Name, id_base, id_count, dlc, fd, e2e, rate_hz, rate_per, doc)
//     id_base   lowest 11-bit ID; lower IDs win arbitration, so the order is the priority:
//               e-stop, setpoints, commands, sensors, status, telemetry, self-test, heartbeat,
//               parameters
//     id_count  IDs used: per-node messages add the node index (0..id_count-1) to id_base
//     dlc       payload bytes; fields are packed little-endian from byte 0, the rest is padding
//     fd        CAN FD frame with BRS (true) or classic CAN (false)
//     e2e       kNone, kImplicitEpoch (the sender's epoch comes from its heartbeat and is mixed
//               into the CRC), kExplicitEpoch (the frame carries its sender's epoch itself)
//     rate_hz   worst-case rate used for the bus-load budget, per `rate_per`
//     rate_per  kPerBus, kPerReel, kPerFtNode, kPerImuNode (the bus that carries that sensor),
//               kPerHost (each host sender)
//
// CDLI_FIELDS_<Name>(F):
//   F(name, wire, ctype, count, scale, offset, unit, min, max, role, doc)
//     physical = raw * scale + offset; [min, max] is the physical range, checked on encode
//     and decode; the resolution is `scale`. role marks the E2E fields the codec fills itself.
#pragma once

// clang-format off
#define CDLI_MESSAGES(M)                                                                          \
  M(EStop, 0x000U, 1U, 8U, false, kExplicitEpoch, 20.0, kPerHost,                                  \
    "Emergency stop broadcast. Every reel that sees it latches ESTOP and brakes. Classic CAN so "  \
    "that any adapter can send it. Each sender repeats it at 20 Hz while its stop is active.")     \
  M(TensionSetpoints, 0x010U, 1U, 24U, true, kImplicitEpoch, 1000.0, kPerBus,                      \
    "Tension setpoints for every reel of a bus in one broadcast frame, sent by the bridge each "  \
    "control cycle. Slot i belongs to the reel with node index i; reel_mask says which slots "   \
    "are commanded.")                                                                              \
  M(ReelCommand, 0x020U, 16U, 12U, true, kImplicitEpoch, 50.0, kPerBus,                            \
    "Per-node command (ID = base + node): clear faults, arm, disarm, set the cable-length "       \
    "offset (homing), reboot, run the self-test. Answered by the next ReelStatus/SelfTest.")       \
  M(FtWrench, 0x040U, 2U, 16U, true, kImplicitEpoch, 1000.0, kPerFtNode,                           \
    "Six-axis F/T sensor of platform p (ID = base + p), in G_PF at the F/T origin: the foot's "  \
    "action on the platform.")                                                                     \
  M(ImuSample, 0x044U, 2U, 16U, true, kImplicitEpoch, 1000.0, kPerImuNode,                          \
    "IMU of platform p (ID = base + p), in the IMU frame: specific force and angular rate.")       \
  M(ReelStatus, 0x100U, 16U, 16U, true, kImplicitEpoch, 1000.0, kPerReel,                          \
    "Reel status at 1 kHz (ID = base + node): measured tension, cable length and velocity, "     \
    "state, active faults, and the echo of the last accepted setpoint sequence.")                  \
  M(ReelTelemetry, 0x200U, 16U, 32U, true, kImplicitEpoch, 100.0, kPerReel,                        \
    "Slower reel telemetry, round-robin so that each reel sends one at <= 100 Hz.")                \
  M(SelfTestResult, 0x280U, 16U, 16U, true, kImplicitEpoch, 10.0, kPerBus,                         \
    "Result of a reel's built-in self-test (after boot or on command).")                          \
  M(NodeHeartbeat, 0x600U, 16U, 24U, true, kExplicitEpoch, 10.0, kPerReel,                         \
    "Heartbeat of a bus node (reels 0..7, F/T node 8, IMU node 9; ID = base + node) with its "   \
    "firmware version, config hash, the epoch its other frames are protected with, and the "    \
    "reel's watchdog counters (0 on sensor nodes).")                                               \
  M(HostHeartbeat, 0x610U, 4U, 8U, true, kExplicitEpoch, 10.0, kPerHost,                           \
    "Heartbeat of a host sender (ID = base + sender: 0 bridge, 1 dashboard, 2 cli), announcing " \
    "the epoch of its setpoints and commands. Sent at once on start, then at 10 Hz.")             \
  M(ParamRequest, 0x700U, 16U, 12U, true, kImplicitEpoch, 50.0, kPerBus,                           \
    "Parameter get/set/save request to one node (ID = base + node).")                              \
  M(ParamResponse, 0x720U, 16U, 12U, true, kImplicitEpoch, 50.0, kPerBus,                          \
    "Parameter response from one node (ID = base + node).")

#define CDLI_FIELDS_EStop(F)                                                                                     \
  F(sender,        u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 3.0, kSender, "0 bridge, 1 dashboard, 2 cli, 3 other") \
  F(reason,        u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kData, "1 operator, 2 host safety, 3 watchdog, 4 self-test") \
  F(platform_mask, u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kData, "bit 0 left, bit 1 right; 0xFF every node") \
  F(epoch,         u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kEpoch, "sender's epoch (new at each start)") \
  F(seq,           u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kSeq, "sequence counter, per sender") \
  F(crc,           u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_TensionSetpoints(F)                                                                           \
  F(mode,      u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 3.0, kData, "0 disabled, 1 track, 2 hold minimum, 3 controlled stop") \
  F(reel_mask, u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kData, "bit i set: slot i is commanded") \
  F(cycle,     u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kData, "host cycle counter (low 16 bits), for latency") \
  F(tension_N, u16, float,         8, 0.05, 0.0, "N", 0.0, 3000.0, kData, "tension setpoint per slot") \
  F(seq,       u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kSeq, "sequence counter") \
  F(crc,       u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_ReelCommand(F)                                                                               \
  F(sender,  u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 3.0, kSender, "0 bridge, 1 dashboard, 2 cli") \
  F(command, u8,  std::uint8_t,  1, 1.0, 0.0, "", 1.0, 6.0, kData, "1 clear faults, 2 arm (idle to pretension), 3 disarm (to idle), 4 set length offset, 5 reboot, 6 self-test") \
  F(arg,     i32, std::int32_t,  1, 1.0, 0.0, "", -2147483647.0, 2147483647.0, kData, "command argument: cable-length offset in um for command 4, else 0") \
  F(seq,     u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kSeq, "sequence counter, per sender") \
  F(crc,     u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_FtWrench(F)                                                                                 \
  F(force_N_PF,   i16, float,        3, 0.1,  0.0, "N",   -3000.0, 3000.0, kData, "force x, y, z (sensor range +-1250, +-1250, +-2500 N)") \
  F(moment_Nm_PF, i16, float,        3, 0.01, 0.0, "N.m", -320.0, 320.0, kData, "moment x, y, z about the F/T origin (sensor range +-300 N.m)") \
  F(status,       u8,  std::uint8_t, 1, 1.0,  0.0, "",    0.0, 255.0, kData, "bit 0 saturated, bit 1 sensor fault, bit 2 not tared") \
  F(seq,          u8,  std::uint8_t, 1, 1.0,  0.0, "",    0.0, 255.0, kSeq, "sequence counter") \
  F(crc,          u16, std::uint16_t,1, 1.0,  0.0, "",    0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_ImuSample(F)                                                                                \
  F(accel_mps2,  i16, float,        3, 0.005,   0.0, "m/s2",  -160.0, 160.0, kData, "specific force x, y, z (+-16 g)") \
  F(gyro_radps,  i16, float,        3, 0.00125, 0.0, "rad/s", -40.0, 40.0, kData, "angular rate x, y, z (+-2000 deg/s = +-34.9 rad/s)") \
  F(status,      u8,  std::uint8_t, 1, 1.0,     0.0, "",      0.0, 255.0, kData, "bit 0 saturated, bit 1 sensor fault") \
  F(seq,         u8,  std::uint8_t, 1, 1.0,     0.0, "",      0.0, 255.0, kSeq, "sequence counter") \
  F(crc,         u16, std::uint16_t,1, 1.0,     0.0, "",      0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_ReelStatus(F)                                                                               \
  F(tension_N,    u16, float,         1, 0.05,   0.0, "N",   0.0, 3000.0, kData, "measured cable tension") \
  F(length_m,     i32, double,        1, 1e-6,   0.0, "m",   -100.0, 100.0, kData, "cable length from the homed encoder") \
  F(velocity_mps, i16, float,         1, 1e-4,   0.0, "m/s", -3.2, 3.2, kData, "cable velocity, positive paying out") \
  F(state,        u8,  std::uint8_t,  1, 1.0,    0.0, "",    0.0, 7.0, kData, "ReelState: 0 boot, 1 self-test, 2 idle, 3 pretension, 4 active, 5 timeout, 6 fault, 7 e-stop (5-7 latched)") \
  F(faults,       u16, std::uint16_t, 1, 1.0,    0.0, "",    0.0, 65535.0, kData, "active fault bits (FaultBit)") \
  F(setpoint_seq, u8,  std::uint8_t,  1, 1.0,    0.0, "",    0.0, 255.0, kData, "seq of the last accepted TensionSetpoints") \
  F(seq,          u8,  std::uint8_t,  1, 1.0,    0.0, "",    0.0, 255.0, kSeq, "sequence counter") \
  F(crc,          u16, std::uint16_t, 1, 1.0,    0.0, "",    0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_ReelTelemetry(F)                                                                            \
  F(current_A,       i16, float,         1, 0.001, 0.0, "A",  -32.0, 32.0, kData, "measured motor current") \
  F(temperature_C,   i16, float,         1, 0.1,   0.0, "degC", -50.0, 200.0, kData, "driver temperature") \
  F(bus_voltage_V,   u16, float,         1, 0.01,  0.0, "V",  0.0, 600.0, kData, "DC bus voltage") \
  F(loop_time_us,    u16, float,         1, 0.01,  0.0, "us", 0.0, 655.0, kData, "tension-loop execution time, last") \
  F(loop_max_us,     u16, float,         1, 0.01,  0.0, "us", 0.0, 655.0, kData, "tension-loop execution time, maximum since boot") \
  F(overruns,        u16, std::uint16_t, 1, 1.0,   0.0, "",   0.0, 65535.0, kData, "scheduler overruns (saturating)") \
  F(period_misses,   u16, std::uint16_t, 1, 1.0,   0.0, "",   0.0, 65535.0, kData, "control periods outside the +-5 % window (saturating)") \
  F(crc_errors,      u16, std::uint16_t, 1, 1.0,   0.0, "",   0.0, 65535.0, kData, "received frames with a bad CRC (saturating)") \
  F(seq_errors,      u16, std::uint16_t, 1, 1.0,   0.0, "",   0.0, 65535.0, kData, "received frames with a stale, duplicate or out-of-order seq") \
  F(rx_rejected,     u16, std::uint16_t, 1, 1.0,   0.0, "",   0.0, 65535.0, kData, "received frames rejected for ID, DLC or range") \
  F(first_fault,     u16, std::uint16_t, 1, 1.0,   0.0, "",   0.0, 65535.0, kData, "the fault bit that latched first") \
  F(fault_reason,    u8,  std::uint8_t,  1, 1.0,   0.0, "",   0.0, 255.0, kData, "detail code of the first fault") \
  F(uptime_s,        u32, std::uint32_t, 1, 1.0,   0.0, "s",  0.0, 4294967295.0, kData, "seconds since boot") \
  F(seq,             u8,  std::uint8_t,  1, 1.0,   0.0, "",   0.0, 255.0, kSeq, "sequence counter") \
  F(crc,             u16, std::uint16_t, 1, 1.0,   0.0, "",   0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_SelfTestResult(F)                                                                           \
  F(passed,        u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 1.0, kData, "1 when every check passed") \
  F(first_failure, u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 31.0, kData, "index of the first failed check (0 when none)") \
  F(passed_mask,   u32, std::uint32_t, 1, 1.0, 0.0, "", 0.0, 4294967295.0, kData, "bit i: check i ran and passed") \
  F(failed_mask,   u32, std::uint32_t, 1, 1.0, 0.0, "", 0.0, 4294967295.0, kData, "bit i: check i ran and failed") \
  F(detail,        i16, std::int16_t,  1, 1.0, 0.0, "", -32768.0, 32767.0, kData, "measured value of the first failure, check-specific") \
  F(seq,           u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kSeq, "sequence counter") \
  F(crc,           u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_NodeHeartbeat(F)                                                                            \
  F(fw_version,  u32, std::uint32_t, 1, 1.0, 0.0, "", 0.0, 4294967295.0, kData, "major << 16 | minor << 8 | patch") \
  F(config_hash, u32, std::uint32_t, 1, 1.0, 0.0, "", 0.0, 4294967295.0, kData, "FNV-1a of the node's parameter set") \
  F(epoch,       u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kEpoch, "epoch of this node's frames (new at each boot)") \
  F(state,       u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 7.0, kData, "ReelState for reels; 0 boot or 4 active for sensor nodes") \
  F(uptime_s,    u16, std::uint16_t, 1, 1.0, 0.0, "s", 0.0, 65535.0, kData, "seconds since boot (saturating)") \
  F(host_timeouts, u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kData, "setpoint-watchdog trips since boot: no valid setpoint within the timeout while energised (saturating)") \
  F(period_misses, u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kData, "control periods outside the +-5 % window since boot (saturating)") \
  F(rx_errors,   u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kData, "received frames rejected for ID, format, DLC, range, CRC or sequence since boot, not counting frames before their sender's heartbeat (saturating)") \
  F(wdg_withheld, u8, std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kData, "hardware-watchdog kicks withheld because a vital task had not run (saturating)") \
  F(reset_cause, u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 5.0, kData, "cause of the last reset: 0 power-on, 1 pin, 2 software, 3 watchdog, 4 brown-out, 5 unknown") \
  F(seq,         u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kSeq, "sequence counter") \
  F(crc,         u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_HostHeartbeat(F)                                                                            \
  F(epoch, u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kEpoch, "epoch of this sender's frames (new at each start)") \
  F(state, u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 6.0, kData, "host state: 0 boot, 1 self-test, 2 ready, 3 armed, 4 active, 5 safe stop, 6 e-stop") \
  F(flags, u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kData, "bit 0 real-time scheduling active") \
  F(seq,   u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kSeq, "sequence counter") \
  F(crc,   u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_ParamRequest(F)                                                                             \
  F(sender,   u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 3.0, kSender, "0 bridge, 1 dashboard, 2 cli") \
  F(op,       u8,  std::uint8_t,  1, 1.0, 0.0, "", 1.0, 3.0, kData, "1 get, 2 set, 3 save to non-volatile storage") \
  F(param_id, u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kData, "parameter index") \
  F(value,    f32, float,         1, 1.0, 0.0, "", -3.4e38, 3.4e38, kData, "value to set (SI units of the parameter)") \
  F(seq,      u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kSeq, "sequence counter, per sender") \
  F(crc,      u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")

#define CDLI_FIELDS_ParamResponse(F)                                                                            \
  F(op,       u8,  std::uint8_t,  1, 1.0, 0.0, "", 1.0, 3.0, kData, "the request's op") \
  F(param_id, u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kData, "parameter index") \
  F(result,   u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 5.0, kData, "0 ok, 1 unknown id, 2 out of range, 3 read-only, 4 storage error, 5 refused while armed") \
  F(value,    f32, float,         1, 1.0, 0.0, "", -3.4e38, 3.4e38, kData, "current value") \
  F(seq,      u8,  std::uint8_t,  1, 1.0, 0.0, "", 0.0, 255.0, kSeq, "sequence counter") \
  F(crc,      u16, std::uint16_t, 1, 1.0, 0.0, "", 0.0, 65535.0, kCrc, "CRC-16/CCITT-FALSE, see E2E")
// clang-format on
