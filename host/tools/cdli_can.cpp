// SPDX-License-Identifier: Apache-2.0
// cdli-can: the protocol from the command line — bus load, generated docs, candump encode and
// decode, and a live dump/send on any CanPort backend.
#include <poll.h>
#include <time.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>
#include <string_view>
#include <vector>

#include "busload.hpp"
#include "can/can_backends.hpp"
#include "candump.hpp"
#include "cdli/protocol/protocol.hpp"
#include "plot.hpp"
#include "protocol_doc.hpp"

namespace {

using namespace cdli;
using namespace cdli::protocol;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

int usage() {
  std::fputs(
      "usage: cdli-can <command> [args]\n"
      "  busload [--png FILE]    worst-case load of every bus layout; the chosen one in detail\n"
      "  table                   the message table (ID, name, DLC, rate)\n"
      "  gen-doc | gen-dbc       docs/protocol.md | docs/cdli.dbc, generated from the table\n"
      "  decode [FILE]           candump log (stdin by default) -> every field, named, with units\n"
      "  encode MSG [--node N] [--epoch E] [--iface IF] field=value ... \n"
      "                          one frame as a candump log line; arrays as f=a,b,c\n"
      "  dump SPEC [--decode]    print frames received on SPEC (socketcan:IF, udp:GROUP:PORT) as candump\n"
      "  send SPEC [FILE]        send candump log lines (stdin by default) on SPEC, in order\n",
      stderr);
  return 2;
}

double now_s() {
  timespec ts{};
  (void)clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

int cmd_table() {
  std::printf("%-7s %-18s %4s %-8s %8s  %s\n", "ID", "message", "DLC", "format", "rate_Hz", "per");
  for (const auto& m : kMessages) {
    std::printf("0x%03X%s %-18s %4u %-8s %8.0f  %s\n", static_cast<unsigned>(m.id_base),
                (m.id_count > 1U) ? "+n" : "  ", m.name, static_cast<unsigned>(m.dlc), m.fd ? "FD+BRS" : "classic",
                m.rate_hz,
                (m.rate_per == RatePer::kPerBus)       ? "bus"
                : (m.rate_per == RatePer::kPerReel)    ? "reel"
                : (m.rate_per == RatePer::kPerFtNode)  ? "F/T node"
                : (m.rate_per == RatePer::kPerImuNode) ? "IMU node"
                                                       : "host sender");
  }
  return 0;
}

int cmd_decode(int argc, char** argv) {
  FILE* in = stdin;
  if (argc >= 3) {
    in = std::fopen(argv[2], "r");
    if (in == nullptr) {
      std::fprintf(stderr, "cdli-can decode: cannot open %s: %s\n", argv[2], std::strerror(errno));
      return 1;
    }
  }
  tools::FrameDecoder dec;
  char buf[512];
  unsigned lineno = 0U;
  unsigned bad = 0U;
  while (std::fgets(buf, sizeof(buf), in) != nullptr) {
    ++lineno;
    std::string_view line(buf);
    if (line.find_first_not_of(" \t\r\n") == std::string_view::npos) {
      continue;
    }
    tools::LogLine l;
    std::string err;
    if (!tools::parse_candump(line, l, err)) {
      std::printf("line %u: unparsable: %s\n", lineno, err.c_str());
      ++bad;
      continue;
    }
    std::printf("(%.6f) %s %s\n", l.timestamp_s, l.iface.c_str(), dec.describe(l.frame).c_str());
  }
  if (in != stdin) {
    (void)std::fclose(in);
  }
  return (bad == 0U) ? 0 : 1;
}

int cmd_encode(int argc, char** argv) {
  if (argc < 3) {
    return usage();
  }
  const MessageSpec* m = nullptr;
  for (const auto& s : kMessages) {
    if (std::string_view(s.name) == argv[2]) {
      m = &s;
    }
  }
  if (m == nullptr) {
    std::fprintf(stderr, "cdli-can encode: unknown message '%s' (see `cdli-can table`)\n", argv[2]);
    return 2;
  }
  unsigned long node = 0UL;
  unsigned long epoch = 0UL;
  std::string iface = "can0";
  double v[kMaxValues]{};
  for (int i = 3; i < argc; ++i) {
    const std::string_view a(argv[i]);
    if ((a == "--node" || a == "--epoch" || a == "--iface") && (i + 1 < argc)) {
      const char* val = argv[++i];
      if (a == "--iface") {
        iface = val;
      } else {
        char* end = nullptr;
        const unsigned long x = std::strtoul(val, &end, 0);
        if (end == val || *end != '\0') {
          std::fprintf(stderr, "cdli-can encode: bad number '%s' for %s\n", val, argv[i - 1]);
          return 2;
        }
        (a == "--node" ? node : epoch) = x;
      }
      continue;
    }
    const auto eq = a.find('=');
    if (eq == std::string_view::npos) {
      std::fprintf(stderr, "cdli-can encode: expected field=value, got '%s'\n", argv[i]);
      return 2;
    }
    const std::string_view fname = a.substr(0, eq);
    std::size_t vi = 0U;
    std::size_t k = 0U;
    for (; k < m->n_fields; ++k) {
      if (fname == m->fields[k].name) {
        break;
      }
      vi += m->fields[k].count;
    }
    if (k == m->n_fields) {
      std::fprintf(stderr, "cdli-can encode: %s has no field '%.*s'\n", m->name, static_cast<int>(fname.size()),
                   fname.data());
      return 2;
    }
    std::string vals(a.substr(eq + 1));
    const char* p = vals.c_str();
    for (std::size_t e = 0U; e < m->fields[k].count; ++e) {
      char* end = nullptr;
      v[vi + e] = std::strtod(p, &end);
      if (end == p) {
        std::fprintf(stderr, "cdli-can encode: field %s needs %u value(s)\n", m->fields[k].name,
                     static_cast<unsigned>(m->fields[k].count));
        return 2;
      }
      p = (*end == ',') ? end + 1 : end;
    }
  }
  if (node > 255UL || epoch > 0xFFFFUL) {
    std::fprintf(stderr, "cdli-can encode: node or epoch out of range\n");
    return 2;
  }
  tools::LogLine l;
  l.timestamp_s = now_s();
  l.iface = iface;
  const CodecResult r = encode_values(*m, static_cast<std::uint8_t>(node), v, value_count(*m),
                                      static_cast<std::uint16_t>(epoch), l.frame);
  if (!r.ok()) {
    std::fprintf(stderr, "cdli-can encode: %s%s%s\n", to_string(r.status),
                 (r.status == CodecStatus::kOutOfRange) ? " in field " : "",
                 (r.status == CodecStatus::kOutOfRange) ? m->fields[r.field].name : "");
    return 1;
  }
  std::printf("%s\n", tools::format_candump(l).c_str());
  return 0;
}

int cmd_dump(int argc, char** argv) {
  if (argc < 3) {
    return usage();
  }
  const bool decode = (argc >= 4) && (std::string_view(argv[3]) == "--decode");
  auto opened = can::open_port(argv[2]);
  if (!opened.port) {
    std::fprintf(stderr, "cdli-can dump: %s\n", opened.error.c_str());
    return 1;
  }
  (void)std::signal(SIGINT, on_signal);
  (void)std::signal(SIGTERM, on_signal);
  tools::FrameDecoder dec;
  // candump names the interface; a UDP or in-memory bus is named by its scheme.
  const std::string_view spec(argv[2]);
  const std::string iface(spec.starts_with("socketcan:") ? spec.substr(10) : spec.substr(0, spec.find(':')));
  while (g_stop == 0) {
    can::Frame f;
    const can::PortStatus st = opened.port->receive(f);
    if (st == can::PortStatus::kWouldBlock) {
      timespec ts{0, 200000};
      (void)nanosleep(&ts, nullptr);
      continue;
    }
    if (st != can::PortStatus::kOk) {
      std::fprintf(stderr, "cdli-can dump: receive: %s\n", to_string(st));
      continue;
    }
    tools::LogLine l{now_s(), iface, f};
    if (decode) {
      std::printf("%s  %s\n", tools::format_candump(l).c_str(), dec.describe(f).c_str());
    } else {
      std::printf("%s\n", tools::format_candump(l).c_str());
    }
    (void)std::fflush(stdout);
  }
  return 0;
}

int cmd_send(int argc, char** argv) {
  if (argc < 3) {
    return usage();
  }
  auto opened = can::open_port(argv[2]);
  if (!opened.port) {
    std::fprintf(stderr, "cdli-can send: %s\n", opened.error.c_str());
    return 1;
  }
  FILE* in = stdin;
  if (argc >= 4) {
    in = std::fopen(argv[3], "r");
    if (in == nullptr) {
      std::fprintf(stderr, "cdli-can send: cannot open %s: %s\n", argv[3], std::strerror(errno));
      return 1;
    }
  }
  char buf[512];
  unsigned sent = 0U;
  unsigned failed = 0U;
  while (std::fgets(buf, sizeof(buf), in) != nullptr) {
    tools::LogLine l;
    std::string err;
    if (!tools::parse_candump(buf, l, err)) {
      std::fprintf(stderr, "cdli-can send: skipping line: %s\n", err.c_str());
      ++failed;
      continue;
    }
    can::PortStatus st = opened.port->send(l.frame);
    for (int tries = 0; (st == can::PortStatus::kWouldBlock) && (tries < 100); ++tries) {
      timespec ts{0, 100000};
      (void)nanosleep(&ts, nullptr);
      st = opened.port->send(l.frame);
    }
    if (st == can::PortStatus::kOk) {
      ++sent;
    } else {
      std::fprintf(stderr, "cdli-can send: %s\n", to_string(st));
      ++failed;
    }
  }
  if (in != stdin) {
    (void)std::fclose(in);
  }
  std::fprintf(stderr, "cdli-can send: %u frames sent, %u failed\n", sent, failed);
  return (failed == 0U) ? 0 : 1;
}

// One bar per bus of every layout, the 60 % budget as a line.
std::string plot_busload(const std::string& path) {
  util::Plot p;
  p.title = "Worst-case CAN FD bus load per platform bus (1 / 5 Mbit/s)";
  p.ylabel = "load [%]";
  util::Series within;
  within.title = "within budget";
  within.style = "boxes fill solid 0.6 lc rgb '#2a9d4a'";
  util::Series over;
  over.title = "over budget";
  over.style = "boxes fill solid 0.6 lc rgb '#d62828'";
  std::string xtics = "set xtics rotate by -30 (";
  double x = 0.0;
  for (const auto& l : tools::kLayouts) {
    for (const auto& b : tools::bus_loads(l)) {
      auto& s = (b.load <= tools::kMaxBusLoad) ? within : over;
      s.x.push_back(x);
      s.y.push_back(b.load * 100.0);
      char t[96];
      (void)std::snprintf(t, sizeof(t), "%s\"%s: %s\" %.0f", (x > 0.0) ? ", " : "", l.name, b.bus.c_str(), x);
      xtics += t;
      x += 1.0;
    }
  }
  p.series = {within, over};
  p.extra = {xtics + ")",
             "set boxwidth 0.7",
             "set yrange [0:110]",
             "set xrange [-0.7:" + std::to_string(x - 0.3) + "]",
             "set arrow from -0.7,60 to " + std::to_string(x - 0.3) + ",60 nohead dt 2 lw 2 lc rgb 'red'",
             "set label '60 % budget' at " + std::to_string(x - 1.6) + ",63"};
  return util::render_png(p, path);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    return usage();
  }
  const std::string_view cmd(argv[1]);
  if (cmd == "busload") {
    std::fputs(tools::busload_report().c_str(), stdout);
    if ((argc >= 4) && (std::string_view(argv[2]) == "--png")) {
      const std::string err = plot_busload(argv[3]);
      if (!err.empty()) {
        std::fprintf(stderr, "cdli-can busload: %s\n", err.c_str());
        return 1;
      }
      std::printf("\nwrote %s\n", argv[3]);
    }
    return (tools::max_load(tools::bus_loads(tools::kShippedLayout)) <= tools::kMaxBusLoad) ? 0 : 1;
  }
  if (cmd == "table") return cmd_table();
  if (cmd == "gen-doc") {
    std::fputs(tools::protocol_markdown().c_str(), stdout);
    return 0;
  }
  if (cmd == "gen-dbc") {
    std::fputs(tools::protocol_dbc().c_str(), stdout);
    return 0;
  }
  if (cmd == "decode") return cmd_decode(argc, argv);
  if (cmd == "encode") return cmd_encode(argc, argv);
  if (cmd == "dump") return cmd_dump(argc, argv);
  if (cmd == "send") return cmd_send(argc, argv);
  return usage();
}
