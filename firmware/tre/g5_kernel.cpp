#include "firmware/tre/g5_kernel.hpp"

#include <algorithm>

#include "firmware/tre/cut_render.hpp"

namespace rtlm::tre {

G5Frame run_g5_frame(const View& view, const RenderSettings& rs, const MapView& map, const ShadeParams& shade,
                     const KernelMix& mix, const PrepCosts& prep, g5::G5Core& core) {
  core.reset_counts();
  // One thread: all cuts in order (one "SPE", one region set).
  FramePlan plan = plan_frame(view, rs, map, 1, 0, prep);
  std::vector<WorkBlock> blocks = plan.blocks;
  std::sort(blocks.begin(), blocks.end(), [](const WorkBlock& a, const WorkBlock& b) { return a.cut < b.cut; });
  G5Frame out;
  out.accum.assign(static_cast<std::size_t>(rs.width) * static_cast<std::size_t>(rs.height), AccumPixel{});
  // Addresses for the cache model: the map at 0, the accumulation buffer after it.
  const std::uint64_t accum_base = (map.pitch * static_cast<std::uint64_t>(map.info.height) * 4u + 4095u) / 4096u * 4096u;
  core.execute(static_cast<double>(plan.prep_cycles) / core.params().cpi);  // frame prep on the same core
  const ShadeCost shade_t = shade_terrain_cost(shade), shade_s = shade_sky_cost(shade);
  for (const WorkBlock& b : blocks) {
    const CutCounters before = out.cuts;
    auto fetch = [&](int x, int y) {
      core.access((static_cast<std::uint64_t>(y) * map.pitch + static_cast<std::uint64_t>(x)) * 4u, 4);
      ++out.accesses;
      return map.at(x, y);
    };
    auto splat = [&](int x, int y, const Rgb& c) {
      if (x < 0 || y < 0 || x >= rs.width || y >= rs.height) return false;
      if (region_of_pixel(plan.header, x, y) != b.region) return false;
      const std::uint64_t off = accum_offset(x, y, rs.height);
      core.access(accum_base + off, 16);
      ++out.accesses;
      AccumPixel& p = out.accum[off / 16];
      p.r += c.r;
      p.g += c.g;
      p.b += c.b;
      p.count += 1;
      return true;
    };
    render_cut(plan.header, b, shade, map.info, fetch, splat, out.cuts, nullptr);
    BlockInstructions n = block_instructions(mix, before, out.cuts, shade_t, shade_s);
    n.misses -= mix.miss_per_block;  // the G5 has always left these out (kept: the same results)
    core.execute(n.total());
  }
  out.seconds = core.seconds();
  out.instructions = core.instructions();
  out.stall_cycles = core.stall_cycles();
  out.l1_misses = core.l1().misses();
  out.l2_misses = core.l2().misses();
  return out;
}

}  // namespace rtlm::tre
