#pragma once
// Stopping a run from outside: the process-wide request that SIGINT and SIGTERM record, and
// checkpoints for the long host-side jobs before and after the simulation (loading a mesh,
// partitioning it, generating a terrain) so that a signal ends those within about a second
// too, with progress shown meanwhile (docs/reliability.md, Interruptions).
//
// The simulation itself polls interrupt_requested() between time steps
// (Simulation::set_interrupt_poll); a builder calls tlm::checkpoint() in its loops, which
// throws tlm::Interrupted when a stop is asked for.
#include <chrono>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <string>
#include <string_view>

namespace tlm {

// --- The request --------------------------------------------------------------------------
// This flag is the only process-wide state of the kernel. It has to be global: a POSIX signal
// handler receives no context pointer, and all it may safely do is store to a lock-free
// atomic.
void request_interrupt() noexcept;
bool interrupt_requested() noexcept;
void clear_interrupt() noexcept;
// The signal that requested the interrupt (SIGINT, SIGTERM), or 0 (none, or a request from
// code), and its name ("SIGINT", "SIGTERM", "" for none).
int interrupt_signal() noexcept;
const char* interrupt_signal_name() noexcept;
// Installs a SIGINT and a SIGTERM handler (Ctrl-C; what batch schedulers, `timeout` and Dask
// send) that only record the request. Each is one-shot (SA_RESETHAND): a second signal gets
// the default action and kills a run that does not poll the flag. Throws std::runtime_error
// if sigaction fails.
void install_signal_handlers();

// --- Long host-side jobs -----------------------------------------------------------------
// Thrown by checkpoint() when a stop was requested; what() names the job that was stopped.
class Interrupted : public std::runtime_error {
 public:
  explicit Interrupted(const std::string& job)
      : std::runtime_error("interrupted while " + job), job_(job) {}
  const std::string& job() const { return job_; }

 private:
  std::string job_;
};

// One run's stop predicate and progress display for the host-side jobs it starts, installed
// for the creating thread for the object's lifetime (RAII; nests: the previous one is
// restored). Worker threads a job starts join it with HostWork::Join. Both callbacks may be
// empty; they are called under a lock, at most every 200 ms, so they need not be cheap or
// thread-safe.
class HostWork {
 public:
  using StopFn = std::function<bool()>;
  // `job` is what checkpoint() was given, `fraction` in [0, 1] or negative when unknown.
  using ProgressFn = std::function<void(std::string_view job, double fraction)>;
  HostWork(StopFn stop, ProgressFn progress);
  ~HostWork();
  HostWork(const HostWork&) = delete;
  HostWork& operator=(const HostWork&) = delete;

  // The calling thread's HostWork, or nullptr.
  static HostWork* current() noexcept;

  // Makes `work` (may be null) the calling worker thread's HostWork while it lives.
  class Join {
   public:
    explicit Join(HostWork* work) noexcept;
    ~Join();
    Join(const Join&) = delete;
    Join& operator=(const Join&) = delete;

   private:
    HostWork* previous_;
  };

 private:
  friend void checkpoint(std::string_view, double);
  bool poll(std::string_view job, double fraction);  // true: stop

  StopFn stop_;
  ProgressFn progress_;
  HostWork* previous_;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point last_;
  bool stopping_ = false;
};

// Called from a long host-side loop: throws Interrupted(job) when a signal arrived or the
// thread's HostWork's stop predicate says so, and shows progress (`fraction` done, or < 0).
// Costs a relaxed atomic load and a clock read; without a HostWork only the signal counts.
void checkpoint(std::string_view job, double fraction = -1.0);

}  // namespace tlm
