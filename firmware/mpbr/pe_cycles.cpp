// firmware/mpbr/pe_cycles.hpp: a frame's PE-cycles by task kind and stage.
#include "firmware/mpbr/pe_cycles.hpp"

#include <stdexcept>

#include <fmt/format.h>

namespace rtlm::mpbr {

const char* to_string(BudgetStage s) {
  switch (s) {
    case BudgetStage::RaySetup: return "ray_setup";
    case BudgetStage::Bbie: return "bbie";
    case BudgetStage::Traversal: return "traversal";
    case BudgetStage::Tie: return "tie";
    case BudgetStage::ObjmemLoad: return "objmem_load";
    case BudgetStage::PamemRead: return "pamem_read";
    case BudgetStage::Shading: return "shading";
    case BudgetStage::March: return "march";
    case BudgetStage::ResultWrite: return "result_write";
    case BudgetStage::ReadStall: return "read_stall";
    case BudgetStage::WriteStall: return "write_stall";
  }
  return "?";
}

std::uint64_t PeCycles::stage(BudgetStage s) const {
  std::uint64_t n = 0;
  for (const auto& row : kind_stage) n += row[static_cast<std::size_t>(s)];
  return n;
}

std::uint64_t PeCycles::kind(TaskKind k) const {
  std::uint64_t n = 0;
  for (auto v : kind_stage[static_cast<std::size_t>(k)]) n += v;
  return n;
}

std::uint64_t PeCycles::busy() const {
  std::uint64_t n = 0;
  for (const auto& row : kind_stage)
    for (auto v : row) n += v;
  return n;
}

PeCycles& PeCycles::operator+=(const PeCycles& o) {
  if (pes != o.pes && pes != 0) throw std::logic_error("PeCycles: frames of different PE counts");
  pes = o.pes;
  frame_cycles += o.frame_cycles;
  for (std::size_t k = 0; k < kTaskKinds; ++k)
    for (std::size_t s = 0; s < kBudgetStages; ++s) kind_stage[k][s] += o.kind_stage[k][s];
  idle_between_tasks += o.idle_between_tasks;
  idle_after_last_task += o.idle_after_last_task;
  return *this;
}

PeCycles pe_cycles(const RtFrameStats& kernel, const ArrayResult& array,
                   const SchedulerConfig& sched) {
  auto bad = [](const std::string& m) { throw std::logic_error("PE-cycle accounting: " + m); };
  PeCycles p;
  p.pes = array.pe_busy.size();
  p.frame_cycles = array.total_cycles;
  const auto item = [](const KindLedger& l, CostItem c) {
    return l.compute[static_cast<std::size_t>(c)];
  };
  const auto req = [](const KindLedger& l, Request r) {
    return l.requests[static_cast<std::size_t>(r)];
  };
  const std::uint64_t rd = sched.read_latency, wr = sched.write_latency;
  std::uint64_t kinds_busy = 0;
  for (std::size_t k = 0; k < kAccounts; ++k) {
    if (k >= kTaskKinds) {
      if (array.account_busy[k] != 0)
        bad(fmt::format("{} busy cycles on class {}, not a task kind", array.account_busy[k], k));
      continue;
    }
    const KindLedger& l = kernel.ledger[k];
    auto& row = p.kind_stage[k];
    auto set = [&row](BudgetStage s, std::uint64_t v) { row[static_cast<std::size_t>(s)] = v; };
    set(BudgetStage::RaySetup, item(l, CostItem::RaySetup));
    set(BudgetStage::Bbie, item(l, CostItem::Bbie));
    set(BudgetStage::Traversal, item(l, CostItem::Traversal));
    set(BudgetStage::Tie, item(l, CostItem::Tie));
    set(BudgetStage::ObjmemLoad, item(l, CostItem::SegmentLoad) + req(l, Request::SegmentRead) * rd);
    set(BudgetStage::PamemRead, item(l, CostItem::PamemAddress) + req(l, Request::PamemRead) * rd);
    set(BudgetStage::Shading, item(l, CostItem::Shading));
    set(BudgetStage::March, item(l, CostItem::March));
    set(BudgetStage::ResultWrite, req(l, Request::Write) * wr);
    set(BudgetStage::ReadStall, array.account_read_wait[k]);
    set(BudgetStage::WriteStall, array.account_write_wait[k]);
    const std::uint64_t b = p.kind(static_cast<TaskKind>(k));
    if (b != array.account_busy[k])
      bad(fmt::format("{} tasks: the array counts {} busy cycles, compute + latency + waits give {}",
                      to_string(static_cast<TaskKind>(k)), array.account_busy[k], b));
    kinds_busy += b;
  }
  std::uint64_t pes_busy = 0;
  for (std::size_t i = 0; i < array.pe_busy.size(); ++i) {
    const std::uint64_t busy = array.pe_busy[i];
    const std::uint64_t end = i < array.pe_last_end.size() ? array.pe_last_end[i] : 0;
    if (end < busy || end > array.total_cycles)
      bad(fmt::format("PE {}: busy {} cycles, last task ending at {}, frame {}", i, busy, end,
                      array.total_cycles));
    pes_busy += busy;
    p.idle_between_tasks += end - busy;
    p.idle_after_last_task += array.total_cycles - end;
  }
  if (pes_busy != kinds_busy)
    bad(fmt::format("the PEs are busy {} cycles, the task kinds {}", pes_busy, kinds_busy));
  return p;
}

nlohmann::json to_json(const PeCycles& p, std::uint64_t frames) {
  if (frames == 0) frames = 1;
  auto v = [frames](std::uint64_t x) {
    if (frames == 1) return nlohmann::json(x);
    return nlohmann::json(static_cast<double>(x) / static_cast<double>(frames));
  };
  nlohmann::json by_stage = nlohmann::json::object(), by_kind = nlohmann::json::object(),
                 by_kind_stage = nlohmann::json::object();
  for (std::size_t s = 0; s < kBudgetStages; ++s)
    by_stage[to_string(static_cast<BudgetStage>(s))] = v(p.stage(static_cast<BudgetStage>(s)));
  by_stage["idle_between_tasks"] = v(p.idle_between_tasks);
  by_stage["idle_after_last_task"] = v(p.idle_after_last_task);
  for (std::size_t k = 0; k < kTaskKinds; ++k) {
    const auto kind = static_cast<TaskKind>(k);
    by_kind[to_string(kind)] = v(p.kind(kind));
    nlohmann::json row = nlohmann::json::object();
    for (std::size_t s = 0; s < kBudgetStages; ++s)
      row[to_string(static_cast<BudgetStage>(s))] = v(p.kind_stage[k][s]);
    by_kind_stage[to_string(kind)] = row;
  }
  by_kind["idle"] = v(p.idle());
  return {{"note",
           "PE-cycles per frame: pes x frame_cycles = busy + idle; by_stage and by_kind each sum to "
           "total (firmware/mpbr/pe_cycles.hpp, docs/mpbr-budget.md)"},
          {"pes", p.pes},
          {"frame_cycles", v(p.frame_cycles)},
          {"total", v(p.total())},
          {"busy", v(p.busy())},
          {"idle", v(p.idle())},
          {"by_stage", by_stage},
          {"by_kind", by_kind},
          {"by_kind_stage", by_kind_stage}};
}

}  // namespace rtlm::mpbr
