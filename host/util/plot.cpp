// SPDX-License-Identifier: Apache-2.0
#include "plot.hpp"

#include <sys/wait.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

namespace cdli::util {

namespace {
std::string quote(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}
}  // namespace

std::string render_png(const Plot& p, const std::string& png_path) {
  const std::string tsv = png_path.substr(0, png_path.rfind('.')) + ".tsv";
  {
    std::ofstream out(tsv);
    if (!out) {
      return "plot: cannot write " + tsv + ": " + std::strerror(errno);
    }
    for (std::size_t s = 0; s < p.series.size(); ++s) {
      out << "# " << p.series[s].title << "\n";
      const Series& se = p.series[s];
      const bool has_z = !se.z.empty();
      for (std::size_t i = 0; i < se.x.size() && i < se.y.size() && (!has_z || i < se.z.size()); ++i) {
        out << se.x[i] << '\t' << se.y[i];
        if (has_z) out << '\t' << se.z[i];
        out << '\n';
      }
      out << "\n\n";  // gnuplot data-set separator, addressed by `index`
    }
  }
  FILE* gp = popen("gnuplot 2>&1", "w");
  if (gp == nullptr) {
    return std::string("plot: cannot start gnuplot: ") + std::strerror(errno) + " (make setup installs gnuplot-nox)";
  }
  std::string cmd;
  cmd += "set terminal pngcairo size " + std::to_string(p.width_px) + "," + std::to_string(p.height_px) +
         " noenhanced font 'sans,10'\n";
  cmd += "set output " + quote(png_path) + "\n";
  cmd += "set title " + quote(p.title) + "\nset xlabel " + quote(p.xlabel) + "\nset ylabel " + quote(p.ylabel) + "\n";
  cmd += "set grid\nset key outside right\n";
  for (const auto& e : p.extra) cmd += e + "\n";
  if (!p.raw_plot.empty()) {
    std::string raw = p.raw_plot;
    const std::string key = "$DATA";
    for (std::size_t at = raw.find(key); at != std::string::npos; at = raw.find(key, at)) {
      raw.replace(at, key.size(), quote(tsv));
      at += tsv.size() + 2;
    }
    cmd += raw + "\n";
  } else {
    cmd += "plot ";
    for (std::size_t s = 0; s < p.series.size(); ++s) {
      if (s > 0) cmd += ", ";
      cmd += quote(tsv) + " index " + std::to_string(s) + (p.series[s].z.empty() ? " using 1:2" : " using 1:2:3") +
             " with " + p.series[s].style + " title " + quote(p.series[s].title);
    }
    cmd += "\n";
  }
  (void)std::fputs(cmd.c_str(), gp);
  const int status = pclose(gp);
  if (status != 0) {
    return "plot: gnuplot failed (status " + std::to_string(status) + ") drawing " + png_path;
  }
  return {};
}

}  // namespace cdli::util
