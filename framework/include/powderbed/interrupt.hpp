// Cooperative interruption: SIGINT/SIGTERM ask the run to stop at the next step
// boundary; a second signal terminates at once (a repeat within a second of the first,
// as `timeout` and batch schedulers deliver one request, counts as the same one).
#pragma once

#include <string>

namespace powderbed {

/// Installs the SIGINT/SIGTERM handlers (idempotent).
void installInterruptHandlers();
/// From the first stop signal on, `path` holds the line `interrupted` (written by the
/// signal handler itself, through a temporary beside it renamed over it), so that a process
/// killed while it flushes after the signal (mpirun sends SIGKILL 1 s after SIGTERM) still
/// leaves that word. An empty path stops it, as does a path that reaches 4,096 characters
/// with `.signal.tmp` added (the handler's fixed buffers).
void setInterruptStatusFile(const std::string& path);
/// True once a stop was requested (by a signal or requestStop()).
bool stopRequested();
void requestStop();
/// Clears the request (tests, and between independent runs).
void clearStopRequest();

/// Thrown by modules at a step boundary when stopRequested() is true, after they have
/// flushed what they wrote.
struct Interrupted {
  const char* where;
};

}  // namespace powderbed
