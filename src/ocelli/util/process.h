// Child processes of the `ocelli` binary (the demo's and the tests' nodes and mains):
// started with fork + exec, killed by their parent's death (PR_SET_PDEATHSIG) so none
// outlives a crashed demo or test, stopped by pid only.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

class ChildProcess {
 public:
  ChildProcess() = default;
  ~ChildProcess();  // kills (SIGKILL) and reaps if still running
  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&& other) noexcept;

  // argv[0] is the program path. stdout/stderr go to `log_path` (appended) if given.
  static Result<ChildProcess> Spawn(const std::vector<std::string>& argv,
                                    const std::string& log_path = "");
  pid_t pid() const { return pid_; }
  bool running();
  // Sends `signal` (SIGTERM, SIGKILL, ...) to this child only.
  void Signal(int signal);
  // Waits up to timeout_s; returns the exit code, 128 + signal, or -1 on timeout.
  int Wait(double timeout_s);
  // Peak resident set size, bytes: VmHWM while it runs, the kernel's account of the
  // whole run (wait4's ru_maxrss) once it has ended and been reaped; -1 if unknown.
  int64_t PeakRssBytes() const;

 private:
  pid_t pid_ = -1;
  int status_ = -1;
  int64_t final_peak_rss_bytes_ = -1;
};

// Resident set size and its peak of a process (0: this one), bytes, from
// /proc/<pid>/status (VmRSS, VmHWM); -1 where unknown (no such process, a zombie).
struct MemoryUsage {
  int64_t rss_bytes = -1;
  int64_t peak_rss_bytes = -1;
};
MemoryUsage MemoryOf(pid_t pid = 0);
inline int64_t PeakRssBytes() { return MemoryOf().peak_rss_bytes; }
inline int64_t CurrentRssBytes() { return MemoryOf().rss_bytes; }

// Path of the running executable (/proc/self/exe).
std::string SelfExecutable();

}  // namespace ocelli
