// Progress output for long jobs (tools/progress.h).
#include "tools/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace sb::cli {

ProgressBar::Mode ProgressBar::detect(bool quiet) {
  if (quiet) return Mode::Quiet;
  return isatty(fileno(stderr)) ? Mode::Terminal : Mode::Lines;
}

std::string ProgressBar::format_duration(double s) {
  if (!(s >= 0) || !std::isfinite(s)) return "?";
  const long t = std::lround(s);
  if (t >= 3600) return fmt::format("{}:{:02}:{:02}", t / 3600, (t / 60) % 60, t % 60);
  return fmt::format("{}:{:02}", t / 60, t % 60);
}

void ProgressBar::update(const std::string& text, double fraction, double eta_s, bool force) {
  if (mode_ == Mode::Quiet) return;
  const auto now = clock::now();
  const std::string eta = eta_s >= 0 ? format_duration(eta_s) : "?";
  if (mode_ == Mode::Terminal) {
    const int width = 20, filled = static_cast<int>(std::lround(std::clamp(fraction, 0.0, 1.0) * width));
    std::string line = fmt::format("[{}{}] {:5.1f}% {} ETA {}", std::string(filled, '#'),
                                   std::string(width - filled, '.'), 100.0 * fraction, text, eta);
    std::string pad = line.size() < last_len_ ? std::string(last_len_ - line.size(), ' ') : "";
    std::fprintf(stderr, "\r%s%s", line.c_str(), pad.c_str());
    std::fflush(stderr);
    last_len_ = line.size();
    return;
  }
  if (!force && std::chrono::duration<double>(now - last_).count() < line_every_s_) return;
  last_ = now;
  std::fprintf(stderr, "%5.1f%% %s ETA %s\n", 100.0 * fraction, text.c_str(), eta.c_str());
  std::fflush(stderr);
}

void ProgressBar::finish(const std::string& text) {
  if (mode_ == Mode::Quiet) return;
  if (mode_ == Mode::Terminal) std::fprintf(stderr, "\n");
  std::fprintf(stderr, "%s (%s)\n", text.c_str(),
               format_duration(std::chrono::duration<double>(clock::now() - start_).count()).c_str());
}

}  // namespace sb::cli
