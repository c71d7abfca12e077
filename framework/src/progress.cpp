#include "powderbed/progress.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "powderbed/log.hpp"
#include "powderbed/output_file.hpp"

namespace powderbed {

void RecentRate::reset(double t, std::uint64_t done) {
  first_ = 0, n_ = 1;
  t_[0] = t, done_[0] = done;
}

void RecentRate::add(double t, std::uint64_t done) {
  if (n_ == 0) {
    reset(t, done);
    return;
  }
  const int last = (first_ + n_ - 1) % kSamples;
  if (t - t_[last] < spacing_s_) return;
  // Samples older than the window are dropped once a newer one is in the window too.
  while (n_ > 1 && t - t_[(first_ + 1) % kSamples] >= window_s_)
    first_ = (first_ + 1) % kSamples, --n_;
  if (n_ == kSamples) first_ = (first_ + 1) % kSamples, --n_;
  const int at = (first_ + n_) % kSamples;
  t_[at] = t, done_[at] = done;
  ++n_;
}

double RecentRate::rate(double t, std::uint64_t done) const {
  if (n_ == 0) return 0.0;
  // From the oldest sample add() kept: the newest one a window old (or the first).
  const double span = t - t_[first_];
  if (!(span > 0)) return 0.0;
  return static_cast<double>(done - std::min(done_[first_], done)) / span;
}

ProgressReporter::ProgressReporter(Mode mode, Logger* log, double plain_interval_s)
    : mode_(mode), log_(log), plain_interval_s_(plain_interval_s) {}

ProgressReporter::~ProgressReporter() {
  clearLine();
}

std::string ProgressReporter::formatDuration(double s) {
  char buf[64];
  if (!std::isfinite(s) || s < 0) return "?";
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%.1f s", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof buf, "%dm %02ds", static_cast<int>(s / 60), static_cast<int>(s) % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%dh %02dm", static_cast<int>(s / 3600),
                  (static_cast<int>(s) / 60) % 60);
  }
  return buf;
}

std::string ProgressReporter::formatLine(const std::string& stage, std::uint64_t done,
                                         std::uint64_t total, double elapsed,
                                         const std::string& unit, std::uint64_t start) {
  const double rate =
      elapsed > 0 ? static_cast<double>(done - std::min(start, done)) / elapsed : 0.0;
  return formatRateLine(stage, done, total, rate, elapsed, unit);
}

std::string ProgressReporter::formatRateLine(const std::string& stage, std::uint64_t done,
                                             std::uint64_t total, double rate, double elapsed,
                                             const std::string& unit) {
  char buf[256];
  if (total > 0) {
    const double frac = std::min(1.0, static_cast<double>(done) / static_cast<double>(total));
    const double eta = rate > 0 ? static_cast<double>(total - std::min(done, total)) / rate : NAN;
    std::snprintf(buf, sizeof buf, "%s: %5.1f%% %.3g %s/s ETA %s", stage.c_str(), 100.0 * frac,
                  rate, unit.c_str(), formatDuration(eta).c_str());
  } else {
    std::snprintf(buf, sizeof buf, "%s: %llu %s, %.3g %s/s, %s elapsed", stage.c_str(),
                  static_cast<unsigned long long>(done), unit.c_str(), rate, unit.c_str(),
                  formatDuration(elapsed).c_str());
  }
  return buf;
}

void ProgressReporter::begin(const std::string& stage, std::uint64_t total,
                             const std::string& unit) {
  std::lock_guard<std::mutex> lock(mutex_);
  stage_ = stage;
  unit_ = unit;
  total_ = total;
  done_ = start_done_ = 0;
  note_.clear();
  start_ = last_print_ = Clock::now();
  recent_.reset(0.0, 0);
  active_ = true;
}

void ProgressReporter::setTotal(std::uint64_t total) {
  std::lock_guard<std::mutex> lock(mutex_);
  total_ = total;
}

void ProgressReporter::setStart(std::uint64_t done) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = start_done_ = done;
  start_ = Clock::now();
  recent_.reset(0.0, done);
}

void ProgressReporter::setNote(const std::string& note) {
  std::lock_guard<std::mutex> lock(mutex_);
  note_ = note;
}

void ProgressReporter::update(std::uint64_t done) {
  if (mode_ == Mode::kSilent) return;
  const auto now = Clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = done;
  recent_.add(seconds(now), done);
  const double since = std::chrono::duration<double>(now - last_print_).count();
  const double interval = mode_ == Mode::kTerminal ? 0.2 : plain_interval_s_;
  if (since >= interval) {
    last_print_ = now;
    print(false);
  }
}

void ProgressReporter::end() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!active_) return;
  if (mode_ == Mode::kTerminal && line_shown_) {
    std::cerr << "\r\033[K" << std::flush;
    line_shown_ = false;
  }
  active_ = false;
}

void ProgressReporter::clearLine() {
  // Called from the logger with its own lock held; never takes the logger's lock.
  if (mode_ == Mode::kTerminal && line_shown_) {
    std::cerr << "\r\033[K" << std::flush;
    line_shown_ = false;
  }
}

void ProgressReporter::setFile(const std::string& path) {
  std::lock_guard<std::mutex> lock(mutex_);
  file_ = path;
  file_due_ = true;
}

void ProgressReporter::print(bool) {
  if (!active_) return;
  const auto now = Clock::now();
  const double elapsed = seconds(now);
  std::string line =
      formatRateLine(stage_, done_, total_, recent_.rate(elapsed, done_), elapsed, unit_);
  if (!note_.empty()) line += " (" + note_ + ")";
  if (!file_.empty() && (file_due_ || now - last_file_ >= std::chrono::seconds(5))) {
    file_due_ = false;
    last_file_ = now;
    const auto unix_s = std::chrono::duration_cast<std::chrono::seconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
    try {
      std::error_code ec;
      std::filesystem::create_directories(std::filesystem::path(file_).parent_path(), ec);
      writeFileAtomically(file_, std::to_string(unix_s) + "\n" + line + "\n");
    } catch (const std::exception&) {
      // Advisory: the run goes on without it.
    }
  }
  if (mode_ == Mode::kTerminal) {
    // The logger's lock keeps a log line from landing in the middle of this one.
    std::unique_lock<std::mutex> lock;
    if (log_) lock = std::unique_lock<std::mutex>(log_->mutex());
    std::cerr << "\r\033[K" << line << std::flush;
    line_shown_ = true;
  } else if (log_) {
    log_->info("progress", line);
  } else {
    std::cerr << line << "\n";
  }
}

}  // namespace powderbed
