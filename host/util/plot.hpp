// SPDX-License-Identifier: Apache-2.0
#pragma once
// The one plotting helper every cdli tool that draws a PNG uses: it writes the data as TSV
// beside the image and renders it with gnuplot (Debian's gnuplot-nox, pngcairo or png terminal).

#include <string>
#include <vector>

namespace cdli::util {

struct Series {
  std::string title;
  std::vector<double> x;
  std::vector<double> y;
  std::string style{"lines"};  // any gnuplot `with` style: lines, points, boxes, linespoints
  // Optional third column (heatmaps: `with image`, pm3d). When set, the series is written as
  // x y z rows and plotted `using 1:2:3`.
  std::vector<double> z;
};

struct Plot {
  std::string title;
  std::string xlabel;
  std::string ylabel;
  std::vector<Series> series;
  std::vector<std::string> extra;  // raw gnuplot commands (ranges, xtics, arrows...)
  // Optional raw plot command replacing the generated `plot ...` line; `$DATA` in it stands for
  // the quoted TSV path (series s is `index s`), e.g. "plot $DATA index 0 using 1:2:3 with image".
  std::string raw_plot;
  int width_px{900};
  int height_px{500};
};

// Renders `p` to `png_path` (and `png_path` with .tsv for the data). Returns an empty string on
// success, else a message naming what failed (gnuplot missing, unwritable path...).
[[nodiscard]] std::string render_png(const Plot& p, const std::string& png_path);

}  // namespace cdli::util
