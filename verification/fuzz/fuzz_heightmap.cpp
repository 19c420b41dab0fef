// libFuzzer target: the TRE's heightmap loader (scenes::load_heightmap: header checks, crop
// windows, rows decoded a few at a time, pixel types, the colour image) and its JSON sidecar
// (scenes::read_heightmap_sidecar). Input: 8 control bytes, then the height image; bytes after
// "#colour\n" are the colour image. Control: byte 0 bit 0 crops to the window of bytes 1-4
// (x, y, w, h, one byte each), bit 1 uses the colour image, bits 2-4 pick height_scale_m and
// spacing_m from tables of normal and extreme values, bit 5 sets a water level and snow line.
// When the height image starts with '{' it is a sidecar (s.json) instead, and the colour
// bytes are written as h.png beside it for the sidecar to name.
#include <cstddef>
#include <cstdint>
#include <limits>

#include <OpenImageIO/imageio.h>

#include "scenes/terrain/heightmap.hpp"
#include "verification/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  OIIO::attribute("threads", 1);
  OIIO::attribute("try_all_readers", 0);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace rtlm;
  if (size < 8) return 0;
  const std::uint8_t ctl = data[0];
  const auto [height, colour] =
      fuzz::split(std::string_view(reinterpret_cast<const char*>(data) + 8, size - 8), "#colour\n");
  constexpr double kScales[] = {0.1, 1.0, 1e-300, 1e300};
  constexpr double kSpacings[] = {10.0, 0.5};
  if (!height.empty() && height.front() == '{') {
    fuzz::write_file("h.png", colour);
    const auto side = fuzz::write_file("s.json", height);
    fuzz::run_loader([&] {
      const scenes::HeightmapParams p = scenes::read_heightmap_sidecar(side.string());
      (void)scenes::load_heightmap(p);
    });
    OIIO::geterror();
    return 0;
  }
  scenes::HeightmapParams p;
  p.height_file = fuzz::write_file(std::string("h") + fuzz::image_extension(height), height).string();
  if (ctl & 2) p.colour_file = fuzz::write_file(std::string("c") + fuzz::image_extension(colour), colour).string();
  if (ctl & 1) p.crop = {data[1], data[2], data[3], data[4]};
  p.height_scale_m = kScales[(ctl >> 2) & 3];
  p.spacing_m = kSpacings[(ctl >> 4) & 1];
  if (ctl & 32) {
    p.water_level_m = data[5];
    p.snow_line_m = data[6] * 10.0;
  }
  fuzz::run_loader([&] {
    const scenes::Terrain t = scenes::load_heightmap(p);
    if (t.texels.size() != static_cast<std::size_t>(t.info.width) * static_cast<std::size_t>(t.info.height))
      fuzz::finding("nothing", "load_heightmap: texel count does not match the size");
  });
  OIIO::geterror();
  return 0;
}
