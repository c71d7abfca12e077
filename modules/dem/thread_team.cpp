#include "thread_team.hpp"

#include <algorithm>

namespace powderbed::dem {

ThreadTeam::ThreadTeam(int threads, Options options)
    : opt_(options), requested_(std::max(1, threads)), size_(requested_) {
  next_hold_ = std::max(1, opt_.first_hold);
  check_pending_ = requested_ > 1;  // the start
}

bool ThreadTeam::checked(bool cores_answer) {
  if (!check_pending_) return false;
  check_pending_ = false;
  if (cores_answer) return false;
  ++refused_probes_;
  const int before = size_;
  if (state_ == State::kProbe) {
    // As a probe that measured the full team slower.
    next_hold_ = std::min(2 * next_hold_, std::max(1, opt_.max_hold));
  }
  // At the start: one thread, probed after the first hold (its rate is measured meanwhile).
  hold_ = next_hold_;
  set(1, State::kOne);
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
        return;
      }
      if (short_of_cores) {
        rate_full_ = rate;
        set(1, State::kTryOne);
      }
      return;
    case State::kTryOne:
      ++contended_windows_;
      rate_one_ = rate;
      if (rate_one_ > opt_.margin * rate_full_) {
        hold_ = next_hold_;
        set(1, State::kOne);
      } else {
        cooldown_ = next_hold_;
        next_hold_ = std::min(2 * next_hold_, max_hold);
        set(requested_, State::kFull);
      }
      return;
    case State::kOne:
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
        set(1, State::kOne);
      }
      return;
  }
}

}  // namespace powderbed::dem
