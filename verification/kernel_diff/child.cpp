#include "verification/kernel_diff/child.hpp"

#include <poll.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>

#include "verification/kernel_diff/run.hpp"

namespace kdiff {

ChildResult in_child(const std::function<Trace()>& fn, int timeout_s) {
  ChildResult r;
  int fds[2];
  if (pipe(fds) != 0) {
    r.failure = std::string("pipe: ") + std::strerror(errno);
    return r;
  }
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) {
    r.failure = std::string("fork: ") + std::strerror(errno);
    return r;
  }
  if (pid == 0) {
    close(fds[0]);
    std::string text;
    try {
      text = serialize(fn());
    } catch (const std::exception& e) {
      text = std::string("X interpreter failed: ") + e.what() + "\n";
    }
    const char* p = text.data();
    std::size_t left = text.size();
    while (left > 0) {
      const ssize_t w = write(fds[1], p, left);
      if (w <= 0) _exit(3);
      p += w;
      left -= static_cast<std::size_t>(w);
    }
    _exit(0);
  }
  close(fds[1]);
  std::string text;
  std::array<char, 65536> buf{};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
  bool timed_out = false;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      kill(pid, SIGKILL);
      break;
    }
    pollfd pfd{fds[0], POLLIN, 0};
    const int pr = poll(&pfd, 1, static_cast<int>(left.count()));
    if (pr < 0 && errno == EINTR) continue;
    if (pr == 0) continue;
    const ssize_t n = read(fds[0], buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    text.append(buf.data(), static_cast<std::size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    r.failure = "did not finish within " + std::to_string(timeout_s) + " s";
  } else if (WIFSIGNALED(status)) {
    r.failure = std::string("crashed: ") + strsignal(WTERMSIG(status));
  } else if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    r.failure = "exited with status " + std::to_string(WEXITSTATUS(status));
  } else {
    try {
      r.trace = deserialize(text);
    } catch (const std::exception& e) {
      r.failure = e.what();
    }
  }
  return r;
}

Outcome run_both(const Program& prog, int timeout_s) {
  Outcome o;
  ChildResult a = in_child([&] { return run_on_rtlm(prog); }, timeout_s);
  ChildResult b = in_child([&] { return run_on_systemc(prog); }, timeout_s);
  if (!a.trace || !b.trace) {
    o.failure = (a.trace ? std::string() : "rtlm " + a.failure + "; ") + (b.trace ? std::string() : "SystemC " + b.failure);
    o.cmp.agree = false;
    o.cmp.difference = o.failure;
    return o;
  }
  o.ran = true;
  o.rtlm = std::move(*a.trace);
  o.systemc = std::move(*b.trace);
  o.cmp = compare(o.rtlm, o.systemc);
  return o;
}

}  // namespace kdiff
