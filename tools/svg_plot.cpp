// Per-joint curves as a self-contained SVG (tools/svg_plot.h).
#include "tools/svg_plot.h"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>

namespace sb::cli {

namespace {

constexpr double kWidth = 960, kPanelH = 240, kLeft = 80, kRight = 190, kTop = 56, kGap = 70, kBottom = 56;
const char* const kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"};

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

// A 1-2-5 step giving about `n` intervals over [0, hi].
double nice_step(double hi, int n) {
  if (!(hi > 0)) return 1;
  const double raw = hi / n, p = std::pow(10.0, std::floor(std::log10(raw))), f = raw / p;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

std::string tick_text(double v, double step) {
  const int dec = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  return fmt::format("{:.{}f}", v, std::min(dec, 6));
}

}  // namespace

std::string svg_plot(const std::string& title, const std::vector<std::string>& series,
                     const std::vector<PlotPanel>& panels, const std::vector<PlotShade>& shades, double frame_time) {
  const double H = kTop + panels.size() * kPanelH + (panels.empty() ? 0 : (panels.size() - 1) * kGap) + kBottom;
  const double plot_w = kWidth - kLeft - kRight;
  std::string s = fmt::format(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} {1}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n"
      "<rect width=\"{0}\" height=\"{1}\" fill=\"white\"/>\n"
      "<text x=\"{2}\" y=\"28\" font-size=\"16\" text-anchor=\"middle\">{3}</text>\n",
      kWidth, H, kLeft + plot_w / 2, esc(title));
  for (size_t p = 0; p < panels.size(); ++p) {
    const PlotPanel& pn = panels[p];
    const double y0 = kTop + p * (kPanelH + kGap);
    const int64_t n = pn.curves.cols();
    const double x_hi = std::max<double>(1, static_cast<double>(n - 1));
    double y_hi = 0;
    for (Eigen::Index r = 0; r < pn.curves.rows(); ++r)
      for (Eigen::Index c = 0; c < n; ++c)
        if (std::isfinite(pn.curves(r, c))) y_hi = std::max(y_hi, pn.curves(r, c) * pn.scale);
    const double ystep = nice_step(y_hi > 0 ? y_hi : 1, 5);
    y_hi = std::max(ystep, std::ceil(y_hi / ystep - 1e-9) * ystep);
    auto X = [&](double frame) { return kLeft + plot_w * frame / x_hi; };
    auto Y = [&](double v) { return y0 + kPanelH - kPanelH * std::clamp(v / y_hi, 0.0, 1.0); };
    s += fmt::format("<g>\n<text x=\"{}\" y=\"{}\" font-size=\"14\">{}</text>\n", kLeft, y0 - 10, esc(pn.title));
    for (const PlotShade& sh : shades) {
      const double b = std::clamp(sh.begin, 0.0, x_hi), e = std::clamp(sh.end, 0.0, x_hi);
      if (e <= b) continue;
      s += fmt::format(
          "<rect x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\" fill=\"#bbbbbb\" "
          "fill-opacity=\"0.35\"><title>{}</title></rect>\n",
          X(b), y0, X(e) - X(b), kPanelH, esc(sh.label));
    }
    // Axes, grid and ticks.
    s += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n", kLeft, y0,
                     plot_w, kPanelH);
    for (double v = 0; v <= y_hi + 1e-12 * y_hi; v += ystep) {
      s += fmt::format(
          "<line x1=\"{0}\" x2=\"{1}\" y1=\"{2:.2f}\" y2=\"{2:.2f}\" stroke=\"#e0e0e0\"/>\n"
          "<text x=\"{3}\" y=\"{4:.2f}\" text-anchor=\"end\">{5}</text>\n",
          kLeft, kLeft + plot_w, Y(v), kLeft - 6, Y(v) + 4, tick_text(v, ystep));
    }
    const double secs = x_hi * frame_time, xstep = nice_step(secs, 8);
    for (double t = 0; t <= secs + 1e-9; t += xstep) {
      const double fx = X(t / frame_time);
      s += fmt::format(
          "<line x1=\"{0:.2f}\" x2=\"{0:.2f}\" y1=\"{1}\" y2=\"{2}\" stroke=\"black\"/>\n"
          "<text x=\"{0:.2f}\" y=\"{3}\" text-anchor=\"middle\">{4}</text>\n",
          fx, y0 + kPanelH, y0 + kPanelH + 5, y0 + kPanelH + 18, tick_text(t, xstep));
    }
    s += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">time (s)</text>\n", kLeft + plot_w / 2,
                     y0 + kPanelH + 36);
    s += fmt::format("<text transform=\"translate({},{}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n", kLeft - 52,
                     y0 + kPanelH / 2, esc(pn.y_label));
    for (Eigen::Index r = 0; r < pn.curves.rows(); ++r) {
      std::string pts;
      for (Eigen::Index c = 0; c < n; ++c) {
        const double v = pn.curves(r, c) * pn.scale;
        if (std::isfinite(v)) pts += fmt::format("{:.2f},{:.2f} ", X(static_cast<double>(c)), Y(v));
      }
      const std::string name = r < static_cast<Eigen::Index>(series.size()) ? series[r] : fmt::format("series {}", r);
      s += fmt::format(
          "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"1.4\" points=\"{}\"><title>{}</title>"
          "</polyline>\n",
          kColours[r % 10], pts, esc(name));
    }
    s += "</g>\n";
  }
  // Legend: one swatch per series, then the shading.
  const double lx = kLeft + plot_w + 20;
  for (size_t r = 0; r < series.size(); ++r)
    s += fmt::format(
        "<line x1=\"{0}\" x2=\"{1}\" y1=\"{2}\" y2=\"{2}\" stroke=\"{3}\" stroke-width=\"3\"/>"
        "<text x=\"{4}\" y=\"{5}\">{6}</text>\n",
        lx, lx + 22, kTop + 10 + 20 * r, kColours[r % 10], lx + 28, kTop + 14 + 20 * r, esc(series[r]));
  if (!shades.empty()) {
    const double ly = kTop + 10 + 20 * series.size() + 6;
    s += fmt::format(
        "<rect x=\"{}\" y=\"{}\" width=\"22\" height=\"12\" fill=\"#bbbbbb\" fill-opacity=\"0.6\"/>"
        "<text x=\"{}\" y=\"{}\">transition window</text>\n",
        lx, ly, lx + 28, ly + 10);
  }
  s += "</svg>\n";
  return s;
}

}  // namespace sb::cli
