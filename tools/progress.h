// Training progress output: a one-line bar redrawn in place on a terminal (stage group, iteration,
// it/s, ETA, losses), plain periodic lines otherwise, nothing with --quiet.
#pragma once
#include <chrono>
#include <cstdio>
#include <string>

namespace sb::cli {

class ProgressBar {
 public:
  enum class Mode { Terminal, Lines, Quiet };
  explicit ProgressBar(Mode mode) : mode_(mode), start_(clock::now()), last_(start_) {}
  static Mode detect(bool quiet);

  // `text` is the status; `fraction` of the whole job done; `eta_s` < 0 for unknown. Lines mode prints
  // at most every `line_every_s` seconds (and always when force).
  void update(const std::string& text, double fraction, double eta_s, bool force = false);
  void finish(const std::string& text);
  static std::string format_duration(double s);

 private:
  using clock = std::chrono::steady_clock;
  Mode mode_;
  clock::time_point start_, last_;
  double line_every_s_ = 10.0;
  size_t last_len_ = 0;
};

}  // namespace sb::cli
