#include "powderbed/interrupt.hpp"

#include <fcntl.h>
#include <stdio.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <initializer_list>

namespace powderbed {
namespace {
std::atomic<int> g_signals{0};
std::atomic<bool> g_stop{false};
std::atomic<long long> g_first_ns{0};

// The status file and its temporary as C strings the handler can use; g_status_set says
// they are complete (it is cleared before and set after they change).
constexpr std::size_t kPathMax = 4096;
char g_status_path[kPathMax];
char g_status_tmp[kPathMax];
std::atomic<bool> g_status_set{false};

// Only async-signal-safe calls (POSIX: open, write, close, rename), and errno as the
// interrupted code left it.
void writeStatusFromHandler() {
  if (!g_status_set.load()) return;
  const int saved_errno = errno;
  const int fd = open(g_status_tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    const char word[] = "interrupted\n";
    const bool written = write(fd, word, sizeof word - 1) == static_cast<ssize_t>(sizeof word - 1);
    if (close(fd) == 0 && written) rename(g_status_tmp, g_status_path);
  }
  errno = saved_errno;
}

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
  writeStatusFromHandler();
}
}  // namespace

void setInterruptStatusFile(const std::string& path) {
  g_status_set.store(false);
  const std::string tmp = path + ".signal.tmp";
  if (path.empty() || tmp.size() >= kPathMax) return;
  std::memcpy(g_status_path, path.c_str(), path.size() + 1);
  std::memcpy(g_status_tmp, tmp.c_str(), tmp.size() + 1);
  g_status_set.store(true);
}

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
