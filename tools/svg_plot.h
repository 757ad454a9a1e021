// A self-contained SVG (no scripts, no external fonts or styles) of per-joint curves over time in stacked
// panels, with frame ranges shaded: `skelblend eval --plot` draws L2 velocity and acceleration per joint
// with the transition windows marked, like the blending paper's Figure 4. Axes with ticks, axis labels,
// a legend. Checked by tests/tools/test_cli_eval.cpp (well-formed, one polyline per joint and panel).
#pragma once
#include <Eigen/Dense>
#include <string>
#include <vector>

namespace sb::cli {

struct PlotPanel {
  std::string title, y_label;
  Eigen::MatrixXd curves;  // one row per series, one column per frame
  double scale = 1;        // values are multiplied by this for display (m -> mm: 1000)
};

struct PlotShade {
  double begin = 0, end = 0;  // frames [begin, end)
  std::string label;
};

// Series names label the rows of every panel; frame_time turns frames into the seconds of the x axis.
std::string svg_plot(const std::string& title, const std::vector<std::string>& series,
                     const std::vector<PlotPanel>& panels, const std::vector<PlotShade>& shades, double frame_time);

}  // namespace sb::cli
