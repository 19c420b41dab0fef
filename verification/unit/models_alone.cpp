// Layering guard (docs/architecture.md): the hardware-model library rtlm_models links on its
// own, every object of it (whole archive), without firmware, scenes, platforms or golden
// references. A model that called into those again fails this target at link time. At run
// time it puts a small synthetic U-Net through the IR array model and checks the output's
// shape and that the run did work (the arithmetic itself is tested against the firmware's
// reference in test_mpbr_systolic).
#include <cstdio>

#include "models/mpbr/ir_synth.hpp"
#include "models/mpbr/systolic.hpp"

int main() {
  using namespace rtlm::mpbr;
  ir::UnetSpec spec;
  spec.height = 16, spec.width = 16, spec.base = 4, spec.levels = 2, spec.out_channels = 3;
  const ir::Network net = ir::make_unet(spec);
  SplitMix64 rng(7);
  const ir::QTensor x = ir::random_tensor(3, spec.height, spec.width, rng);
  const IrRun r = run_network(net, x, SystolicParams{}, rtlm::Fidelity::Lt);
  const bool ok = r.output.c == 3 && r.output.h == 16 && r.output.w == 16 && r.output.data.size() == 3u * 16 * 16 &&
                  r.macs > 0 && r.cycles > 0 && r.layers.size() == net.nodes.size() - 1;
  std::printf("models_alone: %s (%lld MACs, %llu cycles)\n", ok ? "ok" : "FAILED", static_cast<long long>(r.macs),
              static_cast<unsigned long long>(r.cycles));
  return ok ? 0 : 1;
}
