// How many of its threads the engine uses right now: all of them, unless one thread is
// measured to be faster, because another process is competing for the cores or because
// these cores give a second thread nothing.
//
// Why: a DEM step crosses about ten OpenMP barriers. When another process holds one of
// two cores, the thread that reaches a barrier first spins (libgomp's default) while its
// partner waits for that very core, and two threads ran 2.5x to 40x slower than one
// (issue 20; bed16k, 1,000 steps: 1.49e6 particle-steps/s on 2 threads against 4.28e6 on
// 1, with one core busy). A passive wait policy fixes the contended case but costs 55 %
// on an idle machine here (futex wake-ups in a VM), so the team adapts instead.
//
// How: the engine times windows of steps (at least `window_s` of wall time). The calling
// thread's CPU time over a window, divided by its wall time, is its share of a core: about
// 1 when the team has its cores (spinning at a barrier counts as CPU), well below 1 when
// it waits in the run queue. Below `contended_share` the team tries one thread for a
// window and keeps it if its rate is clearly (`margin`) higher; on one thread it probes the
// full team again after a hold that doubles while the contention lasts (so a probe costs
// at most a few per cent), and returns to it as soon as the share is back. Each probe, and
// the start, is first checked cheaply (checkPending()).
//
// With nothing else running, a second thread can still be worth nothing: this project's
// vCPUs have a "far" state in which a cache line takes 210-240 ns between them, and two
// threads ran the --figure7 benchmark 10 % slower than one (3.163 s against 2.868 s). The
// share says nothing then (both threads have their cores), so now and then the team runs
// a trial: `trial_windows` windows on one thread, set against the same number of the full
// team's just before, and it keeps whichever had the higher mean rate. On one thread it
// tries the full team the same way (after the quick check), so it returns when the host's
// state does. Each trial that loses doubles the hold before the next, up to
// `max_trial_hold`; in the near state (two threads 1.8x one) a trial costs 0.09 s, under
// 2 % of a run at the first trial and 0.2 % later.
//
// A larger team meets a busy core without its stepping thread seeing it: on 16 cores with
// one taken by another job, one thread of 16 waits for a core at every barrier while the
// others, thread 0 among them, spin (a spin counts as CPU time, so the share stays near
// 1). So the quick check answers with the largest team whose threads all get their cores
// (checkedSize(); the engine halves its way down from the full team), and the team runs
// on that many threads, not on one, for the contention; for a team of over 2 threads the
// check also comes before every trial, which finds a core taken while the team was full.
// With 2 threads all of this is what it was: the largest team is 2 or 1.
//
// The engine gives the same bits on any thread count, so the team size changes only the
// speed, never the result; the decisions may depend on timing.
#pragma once

namespace powderbed::dem {

class ThreadTeam {
 public:
  struct Options {
    double window_s = 0.05;  // shortest window that is judged
    // A core share below this: competing for the cores. One other busy process on two
    // cores leaves each of three tasks about 2/3 of a core; an idle VM's steal dips to
    // 0.8 now and then (measured: 2-9 windows of 180 in a 9 s run).
    double contended_share = 0.75;
    // One thread must beat the full team's rate by this factor to be kept: consecutive
    // windows differ by 10-20 % on a drifting machine, contention costs 2.4-2.9x.
    double margin = 1.15;
    int first_hold = 16;  // windows on one thread before the first probe (0.8 s)
    int max_hold = 256;   // longest hold between probes (12.8 s): a probe costs < 1 %
    // Trials with nothing competing: windows of each size compared (1 to 8), and the
    // windows between trials, first and longest. Both holds are multiplied by
    // `requested - 1`: a trial of one thread costs a larger team more.
    int trial_windows = 4;
    int first_trial_hold = 100;  // 5 s of the full team before the first trial
    int max_trial_hold = 1000;   // 50 s
    // Over 2 threads, windows of the full team between quick checks (5 s): a core taken
    // meanwhile is found within them. A check that passes costs microseconds.
    int full_check_hold = 100;
  };

  /// `threads`: the team the engine was asked for. Below 2 the team never changes.
  explicit ThreadTeam(int threads) : ThreadTeam(threads, Options{}) {}
  ThreadTeam(int threads, Options options);

  /// Threads to run the next step with.
  int size() const { return size_; }
  int requested() const { return requested_; }

  /// Starts a new window (at the start of each Engine::step call: the time between calls
  /// belongs to the caller, not to the team).
  void restart(double wall_s, double cpu_s);
  /// After each step: the wall clock and the calling thread's CPU clock (seconds, any
  /// origin). Returns true when size() changed.
  bool afterStep(double wall_s, double cpu_s) {
    return windowDone(wall_s) && closeWindow(wall_s, cpu_s);
  }
  /// afterStep in two halves, so that the CPU clock (a system call) is read only when a
  /// window ends: counts a step and says whether the window is long enough to judge...
  bool windowDone(double wall_s);
  /// ...then judges it and starts the next one; true when size() changed.
  bool closeWindow(double wall_s, double cpu_s);

  /// Before the first window and before every probe of the full team, the team asks the
  /// engine for a quick check that the full team's threads get their cores (up to 16
  /// empty parallel regions: microseconds each with the cores free, milliseconds while a
  /// thread waits behind another process). A step on two threads behind a busy core took
  /// 30x one thread's on the Figure 7 benchmark, so a probe that fails costs a step of
  /// 0.1 s; a failed check costs one region (5-17 ms there).
  bool checkPending() const { return check_pending_; }
  /// The check's answer: the largest team size (1 to requested()) whose threads all got
  /// their cores. Below requested(): no probe, no trial; the team runs on that many
  /// threads for the contention and doubles its hold (at the start, it begins on them).
  /// Returns true when size() changed.
  bool checkedSize(int largest);
  /// The same for a yes (every thread) or no (one thread).
  bool checked(bool cores_answer) { return checkedSize(cores_answer ? requested_ : 1); }
  /// Probes (and the start) that the quick check turned down.
  long long refusedProbes() const { return refused_probes_; }

  /// Windows judged, and those in which the team was short of cores (share below
  /// contended_share, or running on fewer threads because of it).
  long long windows() const { return windows_; }
  long long contendedWindows() const { return contended_windows_; }
  /// The core share of the last window judged on the full team (1 before any).
  double lastShare() const { return last_share_; }
  /// True while the last windows said another process is competing for the cores.
  bool contended() const {
    return (state_ != State::kFull && !trialling()) || last_share_ < opt_.contended_share;
  }
  /// True while the team runs on one thread because, with nothing competing for the
  /// cores, one thread measured faster than the full team.
  bool oneMeasuredFaster() const { return state_ == State::kOne && idle_one_; }
  /// Trials run with nothing competing (one thread against the full team, either way).
  long long trials() const { return trials_; }

 private:
  // kTrialOne, kTrialFull: the trials; kOne with idle_one_: one thread won a trial.
  enum class State { kFull, kTryOne, kOne, kProbe, kTrialOne, kTrialFull };
  static constexpr int kMaxTrialWindows = 8;
  void judge(double rate, double share);
  void set(int size, State state);
  bool trialling() const {
    return state_ == State::kTrialOne || state_ == State::kTrialFull ||
           (state_ == State::kOne && idle_one_);
  }
  // The last windows' rates on the current size, before a trial.
  void pushRate(double rate);
  void clearRates() { rates_n_ = 0, rates_next_ = 0; }
  double meanRate() const;
  void startTrial(int size, State state);
  bool trialDone(double rate);  // counts a trial window; true when the trial is complete

  Options opt_;
  int requested_, size_;
  State state_ = State::kFull;
  double w0_ = 0.0, c0_ = 0.0;
  long long steps_ = 0;
  bool started_ = false;
  double rate_full_ = 0.0, rate_one_ = 0.0, last_share_ = 1.0;
  int hold_ = 0, next_hold_ = 0, cooldown_ = 0;
  int reduced_ = 1;                  // the team's size while it is short of cores
  bool full_check_ = false;          // the pending check is one of the full team's...
  bool check_before_trial_ = false;  // ...and a trial waits on it
  int check_hold_ = 0;               // windows of the full team to its next check
  long long windows_ = 0, contended_windows_ = 0;
  bool check_pending_ = false;
  long long refused_probes_ = 0;
  // Trials with nothing competing.
  int trial_windows_ = 4, trial_hold_ = 0, next_trial_hold_ = 0, first_trial_hold_ = 0,
      max_trial_hold_ = 0;
  bool idle_one_ = false;
  double rates_[kMaxTrialWindows] = {};
  int rates_n_ = 0, rates_next_ = 0;
  double trial_base_ = 0.0, trial_sum_ = 0.0;
  int trial_n_ = 0;
  long long trials_ = 0;
};

}  // namespace powderbed::dem
