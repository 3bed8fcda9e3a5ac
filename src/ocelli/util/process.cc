#include "ocelli/util/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include "ocelli/util/time.h"

namespace ocelli {

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && running()) {
    ::kill(pid_, SIGKILL);
    Wait(5);
  }
}

ChildProcess::ChildProcess(ChildProcess&& o) noexcept
    : pid_(o.pid_), status_(o.status_), final_peak_rss_bytes_(o.final_peak_rss_bytes_) {
  o.pid_ = -1;
}

ChildProcess& ChildProcess::operator=(ChildProcess&& o) noexcept {
  if (this != &o) {
    this->~ChildProcess();
    pid_ = o.pid_;
    status_ = o.status_;
    final_peak_rss_bytes_ = o.final_peak_rss_bytes_;
    o.pid_ = -1;
  }
  return *this;
}

Result<ChildProcess> ChildProcess::Spawn(const std::vector<std::string>& argv,
                                         const std::string& log_path) {
  if (argv.empty()) return Status::InvalidArgument("spawn: empty argv");
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) return Status::IoError(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    if (!log_path.empty()) {
      const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, STDOUT_FILENO);
        ::dup2(fd, STDERR_FILENO);
        ::close(fd);
      }
    }
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  ChildProcess child;
  child.pid_ = pid;
  return child;
}

bool ChildProcess::running() {
  if (pid_ <= 0) return false;
  if (status_ != -1) return false;
  int st = 0;
  struct rusage usage {};
  const pid_t r = ::wait4(pid_, &st, WNOHANG, &usage);
  if (r == pid_) {
    status_ = st;
    final_peak_rss_bytes_ = static_cast<int64_t>(usage.ru_maxrss) * 1024;  // ru_maxrss: KiB
    return false;
  }
  return r == 0;
}

void ChildProcess::Signal(int signal) {
  if (pid_ > 0 && running()) ::kill(pid_, signal);
}

int ChildProcess::Wait(double timeout_s) {
  if (pid_ <= 0) return -1;
  const int64_t until = MonotonicNs() + static_cast<int64_t>(timeout_s * 1e9);
  while (running()) {
    if (MonotonicNs() > until) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (WIFEXITED(status_)) return WEXITSTATUS(status_);
  if (WIFSIGNALED(status_)) return 128 + WTERMSIG(status_);
  return -1;
}

int64_t ChildProcess::PeakRssBytes() const {
  if (pid_ <= 0) return -1;
  if (status_ != -1) return final_peak_rss_bytes_;
  return MemoryOf(pid_).peak_rss_bytes;
}

MemoryUsage MemoryOf(pid_t pid) {
  std::ifstream in(pid == 0 ? std::string("/proc/self/status")
                            : "/proc/" + std::to_string(pid) + "/status");
  MemoryUsage m;
  std::string line;
  while (std::getline(in, line)) {
    auto kb = [&](const char* key, int64_t* out) {
      const size_t n = std::strlen(key);
      if (line.compare(0, n, key) == 0) *out = std::stoll(line.substr(n)) * 1024;
    };
    kb("VmRSS:", &m.rss_bytes);
    kb("VmHWM:", &m.peak_rss_bytes);
  }
  return m;
}

std::string SelfExecutable() {
  std::error_code ec;
  return std::filesystem::read_symlink("/proc/self/exe", ec).string();
}

}  // namespace ocelli
