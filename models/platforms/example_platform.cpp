#include "models/platforms/example_platform.hpp"

#include <fmt/format.h>

#include <optional>

#include "models/common/memory.hpp"
#include "models/common/traffic_generator.hpp"
#include "tlm/router.hpp"

namespace rtlm {

namespace {

class ExamplePlatform final : public Platform {
 public:
  ExamplePlatform(ModelContext& ctx, const PlatformInfo& info, const FidelityRequest& fidelity) : ctx_(ctx) {
    auto& reg = ctx.params;
    const int n = static_cast<int>(reg.get_int("example.generators", 2, 1, 64, "",
                                               "traffic generators, each with its own address window"));
    // auto: with one generator nothing contends for the memory port, so lt is exact;
    // with several, at models the port's serialisation.
    if (fidelity.tolerance) {
      // Measured classes: one generator (nothing contends) or several sharing the port.
      auto_ = choose(FidelityBounds::builtin(), n == 1 ? "example/single" : "example/shared", *fidelity.tolerance,
                     {{"traffic", "at"}});
      fid_ = auto_->level("traffic");
    } else {
      fid_ = require_level(info, fidelity.level, n == 1 ? Fidelity::Lt : Fidelity::At);
    }
    const tlm::Time router_lat = reg.get_time("example.router.latency", tlm::Time::ns(2), tlm::Time::zero(),
                                              tlm::Time::us(1), "address decode and forwarding latency");
    Memory::Params mp = Memory::declare(reg, "example.memory", Memory::Params{});
    TrafficGenerator::Params gp = TrafficGenerator::declare(reg, "example.generator", TrafficGenerator::Params{});
    const std::uint64_t base = 0x1000'0000;
    const std::uint64_t window = mp.size / static_cast<std::uint64_t>(n);
    if (window < static_cast<std::uint64_t>(gp.bytes))
      throw tlm::ConfigError(fmt::format("example.memory.size = {} bytes leaves {} bytes per generator, less than "
                                         "example.generator.bytes = {}",
                                         mp.size, window, gp.bytes));
    fault_ = reg.get_enum("example.inject_fault", "none", {"none", "address", "deadlock"},
                          "fault injected in frame 0 to exercise error paths: an access to an unmapped "
                          "address, or a wait on an event nobody notifies");
    router_ = std::make_unique<tlm::Router>(ctx.sim, "example.router", router_lat);
    fault_port_.bind(router_->add_input());
    memory_ = std::make_unique<Memory>(ctx, "example.memory", mp);
    router_->add_output(base, mp.size, "memory").bind(memory_->socket);
    for (int i = 0; i < n; ++i) {
      gens_.push_back(std::make_unique<TrafficGenerator>(ctx, fmt::format("example.gen{}", i), gp, fid_, i,
                                                         base + static_cast<std::uint64_t>(i) * window, window));
      gens_.back()->socket().bind(router_->add_input());
    }
  }

  Fidelity fidelity() const override { return fid_; }
  nlohmann::json fidelity_auto() const override {
    return auto_ ? auto_->to_json(FidelityBounds::builtin()) : nlohmann::json(nullptr);
  }

  tlm::Co<void> frame(int index) override {
    if (index == 0 && fault_ == "deadlock") co_await never_;
    if (index == 0 && fault_ == "address") {
      std::uint32_t word = 0;
      tlm::Payload p;
      p.setup(tlm::Command::Read, 0x10, reinterpret_cast<std::uint8_t*>(&word), 4);
      co_await fault_port_.transport(p);
      if (!p.ok()) throw tlm::SimulationError("example.fault: " + p.describe());
    }
    // All generators run concurrently; the frame ends when the last finishes.
    std::vector<tlm::Event*> done;
    std::vector<std::unique_ptr<tlm::Event>> evs;
    for (std::size_t i = 0; i < gens_.size(); ++i) {
      evs.push_back(std::make_unique<tlm::Event>(ctx_.sim, fmt::format("example.gen{}.frame_done", i)));
      done.push_back(evs.back().get());
      ctx_.sim.spawn(fmt::format("example.gen{}.frame{}", i, index),
                     [](TrafficGenerator& g, int f, tlm::Event& e) -> tlm::Co<void> {
                       co_await g.run_frame(f);
                       e.notify(tlm::Time::zero());
                     }(*gens_[i], index, *evs.back()));
    }
    co_await tlm::all_of(done);
  }

  nlohmann::json summary() const override {
    std::uint64_t errors = 0;
    for (const auto& g : gens_) errors += g->data_errors();
    // FNV-1a of the final memory image: equal across fidelity levels (same data, any timing).
    std::uint64_t h = 1469598103934665603ULL;
    for (std::uint8_t b : memory_->contents()) h = (h ^ b) * 1099511628211ULL;
    return {{"generators", gens_.size()},
            {"data_errors", errors},
            {"memory_checksum", fmt::format("{:016x}", h)},
            {"decode_errors", router_->decode_errors()}};
  }

 private:
  ModelContext& ctx_;
  Fidelity fid_ = Fidelity::Lt;
  std::optional<AutoChoice> auto_;
  std::string fault_;
  tlm::Event never_{ctx_.sim, "example.fault.never_notified"};
  tlm::InitiatorSocket fault_port_{"example.fault.init"};
  std::unique_ptr<tlm::Router> router_;
  std::unique_ptr<Memory> memory_;
  std::vector<std::unique_ptr<TrafficGenerator>> gens_;
};

}  // namespace

PlatformInfo example_platform_info() {
  PlatformInfo info;
  info.name = "example";
  info.description = "kernel example: traffic generators -> router -> memory";
  info.levels = {Fidelity::Functional, Fidelity::Lt, Fidelity::At};
  info.build = [levels = info.levels](ModelContext& ctx, const FidelityRequest& fidelity) {
    const PlatformInfo self{"example", "", levels, {}};
    return std::unique_ptr<Platform>(new ExamplePlatform(ctx, self, fidelity));
  };
  return info;
}

}  // namespace rtlm
