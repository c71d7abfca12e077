#include "powderbed/interrupt.hpp"

#include <time.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <initializer_list>

namespace powderbed {
namespace {
std::atomic<int> g_signals{0};
std::atomic<bool> g_stop{false};
std::atomic<long long> g_first_ns{0};

long long monotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);  // async-signal-safe (POSIX)
  return static_cast<long long>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

extern "C" void onSignal(int) {
  const long long now = monotonicNs();
  if (g_signals.load() == 0) g_first_ns.store(now);
  // One interrupt often arrives twice: `timeout`, batch schedulers and shells signal both
  // the process and its group. A repeat within a second is the same request.
  if (g_signals.load() >= 1 && now - g_first_ns.load() < 1000000000LL) return;
  if (g_signals.fetch_add(1) >= 1) {
    // Second signal: the user wants out now. Only async-signal-safe calls here.
    const char msg[] = "\npowderbed: second interrupt, aborting now\n";
    [[maybe_unused]] auto n = write(2, msg, sizeof msg - 1);
    _exit(130);
  }
  g_stop.store(true);
}
}  // namespace

void installInterruptHandlers() {
  static bool installed = false;
  if (installed) return;
  installed = true;
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  // SIGHUP: a closed terminal or ssh session; SIGUSR1: Slurm's --signal before the time
  // limit. Each stops the run as Ctrl-C does, with what was written kept.
  for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGUSR1})
    sigaction(sig, &sa, nullptr);
}

bool stopRequested() {
  return g_stop.load(std::memory_order_relaxed);
}
void requestStop() {
  g_stop.store(true);
}
void clearStopRequest() {
  g_stop.store(false);
  g_signals.store(0);
  g_first_ns.store(0);
}

}  // namespace powderbed
