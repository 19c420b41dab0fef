#pragma once
// C++20 coroutine task type for thread-like processes. A `Co<T>` is lazily started; awaiting
// it from another Co runs it (symmetric transfer) and returns its result, so firmware can be
// written as nested calls: `co_await mfc.get(...)` inside `co_await kernel.run_block(...)`.
#include <coroutine>
#include <exception>
#include <optional>
#include <type_traits>
#include <utility>

namespace tlm {

class Process;

// Shared part of every Co promise: the process the coroutine chain runs in, and who to
// resume when it finishes.
struct PromiseBase {
  Process* process = nullptr;
  std::coroutine_handle<> continuation;
  std::exception_ptr exception;
  // The awaiting coroutine started this one from its await_suspend and is still inside it:
  // finishing now returns there instead of resuming the continuation (see Co::await_suspend).
  bool started_inline = false;
  bool completed = false;

  std::suspend_always initial_suspend() noexcept { return {}; }
  void unhandled_exception() noexcept { exception = std::current_exception(); }
};

// Called when the outermost coroutine of a process finishes (defined in simulation.cpp).
void on_process_body_done(Process* p) noexcept;

namespace detail {
struct FinalAwaiter {
  bool await_ready() const noexcept { return false; }
  template <class P>
  std::coroutine_handle<> await_suspend(std::coroutine_handle<P> h) noexcept {
    auto& pr = h.promise();
    pr.completed = true;
    if (pr.started_inline) return std::noop_coroutine();  // back into Co::await_suspend
    if (pr.continuation) return pr.continuation;
    on_process_body_done(pr.process);
    return std::noop_coroutine();
  }
  void await_resume() const noexcept {}
};
}  // namespace detail

template <class T = void>
class Co;

namespace detail {
template <class T>
struct CoPromise : PromiseBase {
  std::optional<T> value;
  Co<T> get_return_object();
  FinalAwaiter final_suspend() noexcept { return {}; }
  template <class U>
  void return_value(U&& v) {
    value.emplace(std::forward<U>(v));
  }
};
template <>
struct CoPromise<void> : PromiseBase {
  Co<void> get_return_object();
  FinalAwaiter final_suspend() noexcept { return {}; }
  void return_void() noexcept {}
};
}  // namespace detail

template <class T>
class [[nodiscard]] Co {
 public:
  using promise_type = detail::CoPromise<T>;
  using handle_type = std::coroutine_handle<promise_type>;

  Co() noexcept = default;
  explicit Co(handle_type h) noexcept : h_(h) {}
  Co(Co&& o) noexcept : h_(std::exchange(o.h_, {})) {}
  Co& operator=(Co&& o) noexcept {
    if (this != &o) {
      destroy();
      h_ = std::exchange(o.h_, {});
    }
    return *this;
  }
  Co(const Co&) = delete;
  Co& operator=(const Co&) = delete;
  ~Co() { destroy(); }

  bool await_ready() const noexcept { return false; }
  // Runs the child right here. A child that finishes without suspending returns false, so the
  // parent continues on the same stack frame and the stack unwinds; only a child that really
  // suspends leaves the parent suspended, to be resumed by symmetric transfer when it ends.
  // (Symmetric transfer alone would nest one host frame per completed co_await unless the
  // compiler turns it into a tail call, which GCC does not do under sanitizers: a long
  // functional-level loop, where nothing suspends, then overflows the stack.)
  template <class P>
  bool await_suspend(std::coroutine_handle<P> parent) {
    auto& pr = h_.promise();
    pr.process = parent.promise().process;
    pr.continuation = parent;
    pr.started_inline = true;
    h_.resume();
    if (pr.completed) return false;
    pr.started_inline = false;
    return true;
  }
  T await_resume() {
    if (h_.promise().exception) std::rethrow_exception(h_.promise().exception);
    if constexpr (!std::is_void_v<T>) return std::move(*h_.promise().value);
  }

  handle_type handle() const { return h_; }

 private:
  void destroy() {
    if (h_) h_.destroy();
    h_ = {};
  }
  handle_type h_;
};

namespace detail {
template <class T>
Co<T> CoPromise<T>::get_return_object() {
  return Co<T>(std::coroutine_handle<CoPromise<T>>::from_promise(*this));
}
inline Co<void> CoPromise<void>::get_return_object() {
  return Co<void>(std::coroutine_handle<CoPromise<void>>::from_promise(*this));
}
}  // namespace detail

}  // namespace tlm
