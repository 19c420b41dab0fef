#pragma once
// GRTS's task queue as the array sees it (JSSC 2025 Sec. III-B): where each PE's next ray task
// comes from. Two kinds:
//   - WorkloadSource: a fixed list handed out in order (synthetic workloads, the scheduler
//     studies): no dependencies, a task's cost does not depend on who runs it;
//   - a program (firmware/mpbr/rt_program.hpp): the RT kernel runs a task on the PE that takes
//     it, at the moment it takes it, against that PE's own OBJMEM; the rays it spawns become
//     ready only when its completion reaches GRTS (release), so a child never starts before
//     its parent produced it.
// Every scheduling level (cycle, at, lt, functional) calls take and release in the same order
// for the same schedule, so a program gives the same tasks at `cycle` and `at` (tested).
#include <cstddef>
#include <cstdint>

#include "models/mpbr/workload.hpp"

namespace rtlm::mpbr {

class TaskSource {
 public:
  virtual ~TaskSource() = default;
  // GRTS hands PE `pe` a task at `cycle` (the cycle of the refresh or the round start; the
  // task starts refresh_latency later): the task, valid until this PE's next take, or null
  // when no task is ready now. A PE takes a task only after the one before it was released.
  virtual const RayTask* take(std::uint32_t pe, std::uint64_t cycle) = 0;
  // The task PE `pe` took last is done and its completion has reached GRTS (the RTTC's report
  // served, or the barrier's round start): the tasks it spawned join the queue. Called once
  // per taken task, before that PE takes again.
  virtual void release(std::uint32_t pe, std::uint64_t cycle) = 0;
  // No task is ready and none can become ready: every taken task that may still spawn has
  // been released. The run ends when this holds and no PE is running a task.
  virtual bool drained() const = 0;
  // Tasks taken so far.
  virtual std::uint64_t taken() const = 0;
};

// A fixed workload, handed out in order (must outlive the source).
class WorkloadSource final : public TaskSource {
 public:
  explicit WorkloadSource(const Workload& wl) : wl_(wl) {}
  const RayTask* take(std::uint32_t, std::uint64_t) override {
    return next_ == wl_.tasks.size() ? nullptr : &wl_.tasks[next_++];
  }
  void release(std::uint32_t, std::uint64_t) override {}
  bool drained() const override { return next_ == wl_.tasks.size(); }
  std::uint64_t taken() const override { return next_; }
  const Workload& workload() const { return wl_; }

 private:
  const Workload& wl_;
  std::size_t next_ = 0;
};

}  // namespace rtlm::mpbr
