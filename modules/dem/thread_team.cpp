#include "thread_team.hpp"

#include <algorithm>

namespace powderbed::dem {

ThreadTeam::ThreadTeam(int threads, Options options)
    : opt_(options), requested_(std::max(1, threads)), size_(requested_) {
  next_hold_ = std::max(1, opt_.first_hold);
  check_hold_ = std::max(1, opt_.full_check_hold);
  check_pending_ = requested_ > 1;  // the start
  trial_windows_ = std::clamp(opt_.trial_windows, 1, kMaxTrialWindows);
  const int scale = std::max(1, requested_ - 1);
  first_trial_hold_ = std::max(1, opt_.first_trial_hold) * scale;
  max_trial_hold_ = std::max(first_trial_hold_, std::max(1, opt_.max_trial_hold) * scale);
  next_trial_hold_ = trial_hold_ = first_trial_hold_;
}

void ThreadTeam::pushRate(double rate) {
  rates_[rates_next_] = rate;
  rates_next_ = (rates_next_ + 1) % trial_windows_;
  rates_n_ = std::min(rates_n_ + 1, trial_windows_);
}

double ThreadTeam::meanRate() const {
  double sum = 0.0;
  for (int k = 0; k < rates_n_; ++k)
    sum += rates_[k];
  return rates_n_ > 0 ? sum / rates_n_ : 0.0;
}

void ThreadTeam::startTrial(int size, State state) {
  trial_base_ = meanRate();  // the other size's last windows
  trial_sum_ = 0.0, trial_n_ = 0;
  clearRates();
  ++trials_;
  set(size, state);
}

bool ThreadTeam::trialDone(double rate) {
  trial_sum_ += rate;
  return ++trial_n_ >= trial_windows_;
}

bool ThreadTeam::checkedSize(int largest) {
  if (!check_pending_) return false;
  check_pending_ = false;
  largest = std::clamp(largest, 1, requested_);
  const int before = size_;
  if (full_check_) {
    full_check_ = false;
    const bool trial = check_before_trial_;
    check_before_trial_ = false;
    if (largest == requested_) {
      if (trial) startTrial(1, State::kTrialOne);
      return size_ != before;
    }
    // A core was taken while the full team ran, and the stepping thread's share did not
    // show it: the contention, probed as such.
    ++refused_probes_;
    clearRates();
    reduced_ = largest;
    hold_ = next_hold_;
    set(reduced_, State::kOne);
    return size_ != before;
  }
  if (largest == requested_) return false;
  ++refused_probes_;
  if (state_ == State::kTrialFull) {
    // A core was taken while the team ran on one thread by choice: one thread now for
    // the contention, probed as such.
    idle_one_ = false;
    rate_one_ = trial_base_;
  } else if (state_ == State::kProbe) {
    // As a probe that measured the full team slower.
    next_hold_ = std::min(2 * next_hold_, std::max(1, opt_.max_hold));
  }
  // At the start: as many threads as get their cores, probed after the first hold (their
  // rate is measured meanwhile).
  reduced_ = largest;
  hold_ = next_hold_;
  set(reduced_, State::kOne);
  return size_ != before;
}

void ThreadTeam::restart(double wall_s, double cpu_s) {
  w0_ = wall_s, c0_ = cpu_s, steps_ = 0;
  started_ = true;
}

bool ThreadTeam::windowDone(double wall_s) {
  if (requested_ < 2) return false;
  if (!started_) return true;  // closeWindow starts the first window
  ++steps_;
  return wall_s - w0_ >= opt_.window_s;
}

bool ThreadTeam::closeWindow(double wall_s, double cpu_s) {
  if (!started_) {
    restart(wall_s, cpu_s);
    return false;
  }
  const double wall = wall_s - w0_;
  const int before = size_;
  judge(static_cast<double>(steps_) / wall, (cpu_s - c0_) / wall);
  restart(wall_s, cpu_s);
  return size_ != before;
}

void ThreadTeam::set(int size, State state) {
  size_ = size;
  state_ = state;
}

void ThreadTeam::judge(double rate, double share) {
  ++windows_;
  const bool short_of_cores = share < opt_.contended_share;
  const int max_hold = std::max(1, opt_.max_hold);
  switch (state_) {
    case State::kFull:
      last_share_ = share;
      if (short_of_cores) ++contended_windows_;
      if (cooldown_ > 0) {
        --cooldown_;  // the full team was measured faster in spite of the contention
        clearRates();
        return;
      }
      if (short_of_cores) {
        rate_full_ = rate;
        clearRates();
        set(1, State::kTryOne);
        return;
      }
      pushRate(rate);
      {
        const bool trial_due = --trial_hold_ <= 0 && rates_n_ == trial_windows_;
        if (requested_ <= 2) {
          if (trial_due) startTrial(1, State::kTrialOne);
        } else if (!check_pending_ && (trial_due || --check_hold_ <= 0)) {
          // Over 2 threads: a quick check now and then, and before each trial (which
          // starts on its answer).
          check_pending_ = full_check_ = true;
          check_before_trial_ = trial_due;
          check_hold_ = std::max(1, opt_.full_check_hold);
        }
      }
      return;
    case State::kTrialOne:
      // One thread with nothing competing: kept if its mean rate beats the full team's
      // windows just before.
      if (!trialDone(rate)) return;
      if (trial_sum_ / trial_windows_ > trial_base_) {
        idle_one_ = true;
        hold_ = next_trial_hold_;
        set(1, State::kOne);
      } else {
        next_trial_hold_ = std::min(2 * next_trial_hold_, max_trial_hold_);
        trial_hold_ = next_trial_hold_;
        set(requested_, State::kFull);
      }
      return;
    case State::kTrialFull:
      last_share_ = share;
      if (short_of_cores) {
        // Another process came while the team was on one thread by choice: one thread
        // for the contention now, probed as such.
        ++contended_windows_;
        idle_one_ = false;
        rate_one_ = trial_base_;
        reduced_ = 1;
        hold_ = next_hold_;
        set(1, State::kOne);
        return;
      }
      if (!trialDone(rate)) return;
      if (trial_sum_ / trial_windows_ > trial_base_) {  // the full team is faster again
        idle_one_ = false;
        next_trial_hold_ = trial_hold_ = first_trial_hold_;
        set(requested_, State::kFull);
      } else {
        next_trial_hold_ = std::min(2 * next_trial_hold_, max_trial_hold_);
        hold_ = next_trial_hold_;
        set(1, State::kOne);
      }
      return;
    case State::kTryOne:
      ++contended_windows_;
      rate_one_ = rate;
      if (rate_one_ > opt_.margin * rate_full_) {
        reduced_ = 1;
        hold_ = next_hold_;
        set(1, State::kOne);
      } else {
        cooldown_ = next_hold_;
        next_hold_ = std::min(2 * next_hold_, max_hold);
        set(requested_, State::kFull);
      }
      return;
    case State::kOne:
      if (idle_one_) {
        pushRate(rate);
        if (--hold_ <= 0 && rates_n_ == trial_windows_) {
          startTrial(requested_, State::kTrialFull);
          check_pending_ = true;
        }
        return;
      }
      ++contended_windows_;
      rate_one_ = rate;
      if (--hold_ <= 0) {
        set(requested_, State::kProbe);
        check_pending_ = true;
      }
      return;
    case State::kProbe:
      // Judged by its rate first: while its partner waits for a core, the stepping thread
      // spins at the barriers, and a spin counts as CPU time, so a probe's share alone can
      // look like a free core (measured on the Figure 7 benchmark: 2 of 180 windows; each
      // sent the team back to the slow full team and reset the hold).
      last_share_ = share;
      rate_full_ = rate;
      if (opt_.margin * rate_full_ > rate_one_) {  // not clearly slower: the full team
        if (short_of_cores) {
          ++contended_windows_;
          cooldown_ = next_hold_;
        } else {
          next_hold_ = std::max(1, opt_.first_hold);  // the cores are back
        }
        set(requested_, State::kFull);
      } else {
        ++contended_windows_;
        next_hold_ = std::min(2 * next_hold_, max_hold);
        hold_ = next_hold_;
        set(reduced_, State::kOne);
      }
      return;
  }
}

}  // namespace powderbed::dem
