// Progress of long stages: one updating line on a terminal (stage, percent, rate, ETA),
// a plain line every few seconds otherwise. Thread-safe; updates are rate-limited, so
// calling update() every step costs one clock read. The rate and the ETA are those of the
// last minute (RecentRate), not the mean since the start: a stage whose rate changes (a
// cloud that falls fast and then piles up slowly, a placement that slows as its box
// fills, a run paused and continued) would otherwise promise too early an end.
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace powderbed {

class Logger;

/// The rate over the last `window_s` seconds of (time, units done) samples, taken at
/// least `spacing_s` apart; over everything while less than a window has passed.
class RecentRate {
 public:
  explicit RecentRate(double window_s = 60.0, double spacing_s = 1.0)
      : window_s_(window_s), spacing_s_(spacing_s) {}
  void reset(double t, std::uint64_t done);
  /// A sample (kept only if `spacing_s` after the last one kept).
  void add(double t, std::uint64_t done);
  /// Units per second from the newest sample at least a window old (or the first) to
  /// (t, done); 0 before any time has passed.
  double rate(double t, std::uint64_t done) const;

 private:
  static constexpr int kSamples = 128;
  double window_s_, spacing_s_;
  double t_[kSamples] = {};
  std::uint64_t done_[kSamples] = {};
  int first_ = 0, n_ = 0;
};

class ProgressReporter {
 public:
  enum class Mode { kTerminal, kPlain, kSilent };
  explicit ProgressReporter(Mode mode, Logger* log = nullptr, double plain_interval_s = 5.0);
  ~ProgressReporter();

  /// Starts a stage of `total` units (steps, particles); 0 = unknown total.
  void begin(const std::string& stage, std::uint64_t total, const std::string& unit = "steps");
  void update(std::uint64_t done);
  /// Revises the stage's total once it is known better (the ETA follows).
  void setTotal(std::uint64_t total);
  /// A short remark shown at the end of the stage's line until changed ("" for none),
  /// e.g. that another process is competing for the cores. begin() clears it.
  void setNote(const std::string& note);
  /// The units done before this stage began here (a resumed run's): the rate and the ETA
  /// count only what is done from now on.
  void setStart(std::uint64_t done);
  void end();
  /// Also keeps the latest line in `path`, with the time it was written (at most every
  /// few seconds; "" for none), for `powderbed status` to read: "<unix seconds>\n<line>\n".
  /// An advisory file: one that cannot be written is left as it was.
  void setFile(const std::string& path);
  /// Clears a terminal line (before a log line is printed).
  void clearLine();
  Mode mode() const { return mode_; }

  /// "1m 05s", "3.2 s".
  static std::string formatDuration(double seconds);
  /// The line shown, e.g. "spread: 42.0% 1.2e+04 steps/s ETA 1m 05s" (for tests too).
  static std::string formatLine(const std::string& stage, std::uint64_t done, std::uint64_t total,
                                double elapsed_s, const std::string& unit, std::uint64_t start = 0);
  /// The same with the rate given (the recent rate: the ETA is the rest at that rate).
  static std::string formatRateLine(const std::string& stage, std::uint64_t done,
                                    std::uint64_t total, double rate, double elapsed_s,
                                    const std::string& unit);

 private:
  void print(bool final);
  using Clock = std::chrono::steady_clock;
  Mode mode_;
  Logger* log_;
  double plain_interval_s_;
  std::mutex mutex_;
  std::string stage_, unit_, note_, file_;
  std::uint64_t total_ = 0, done_ = 0, start_done_ = 0;
  Clock::time_point start_, last_print_, last_file_;
  bool file_due_ = true;  // the next line goes to file_ whatever the time since the last
  RecentRate recent_;
  double seconds(Clock::time_point t) const {
    return std::chrono::duration<double>(t - start_).count();
  }
  bool active_ = false, line_shown_ = false;
};

/// A module's handle on one stage; ends the stage when destroyed.
class Progress {
 public:
  Progress(ProgressReporter* r, const std::string& stage, std::uint64_t total,
           const std::string& unit = "steps")
      : r_(r) {
    if (r_) r_->begin(stage, total, unit);
  }
  ~Progress() {
    if (r_) r_->end();
  }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  void update(std::uint64_t done) {
    if (r_) r_->update(done);
  }
  void setTotal(std::uint64_t total) {
    if (r_) r_->setTotal(total);
  }
  void setNote(const std::string& note) {
    if (r_) r_->setNote(note);
  }
  void setStart(std::uint64_t done) {
    if (r_) r_->setStart(done);
  }

 private:
  ProgressReporter* r_;
};

}  // namespace powderbed
