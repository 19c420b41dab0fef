#include "tlm/interrupt.hpp"

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>

namespace tlm {

namespace {

// Constant-initialised, so no static-initialisation-order issue; lock-free, so storing
// to it from a signal handler is async-signal-safe.
std::atomic<bool> g_interrupt{false};
static_assert(std::atomic<bool>::is_always_lock_free);

std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

void on_signal(int signo) {
  g_signal.store(signo, std::memory_order_relaxed);
  g_interrupt.store(true, std::memory_order_relaxed);
}

thread_local HostWork* t_work = nullptr;

constexpr auto kPollInterval = std::chrono::milliseconds(200);

}  // namespace

void request_interrupt() noexcept { g_interrupt.store(true, std::memory_order_relaxed); }
bool interrupt_requested() noexcept { return g_interrupt.load(std::memory_order_relaxed); }
void clear_interrupt() noexcept {
  g_interrupt.store(false, std::memory_order_relaxed);
  g_signal.store(0, std::memory_order_relaxed);
}
int interrupt_signal() noexcept { return g_signal.load(std::memory_order_relaxed); }
const char* interrupt_signal_name() noexcept {
  switch (interrupt_signal()) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    default: return "";
  }
}

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND | SA_RESTART;
  for (int s : {SIGINT, SIGTERM})
    if (sigaction(s, &sa, nullptr) != 0)
      throw std::runtime_error(std::string("install_signal_handlers: sigaction failed: ") +
                               std::strerror(errno));
}

HostWork::HostWork(StopFn stop, ProgressFn progress)
    : stop_(std::move(stop)), progress_(std::move(progress)), previous_(t_work),
      last_(std::chrono::steady_clock::now()) {
  t_work = this;
}

HostWork::~HostWork() { t_work = previous_; }

HostWork* HostWork::current() noexcept { return t_work; }

HostWork::Join::Join(HostWork* work) noexcept : previous_(t_work) { t_work = work; }
HostWork::Join::~Join() { t_work = previous_; }

bool HostWork::poll(std::string_view job, double fraction) {
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard lock(mutex_);
  if (stopping_) return true;
  if (now - last_ < kPollInterval) return false;
  last_ = now;
  if (stop_ && stop_()) return stopping_ = true;
  if (progress_) progress_(job, fraction);
  return false;
}

void checkpoint(std::string_view job, double fraction) {
  if (interrupt_requested() || (t_work != nullptr && t_work->poll(job, fraction)))
    throw Interrupted(std::string(job));
}

}  // namespace tlm
