#include <algorithm>
#include <cmath>

#include "scenes/terrain/terrain.hpp"

namespace rtlm::scenes {

namespace {
unsigned quantise(float v, unsigned max) {
  const float c = std::clamp(v, 0.0f, 1.0f);
  return static_cast<unsigned>(std::lround(c * static_cast<float>(max)));
}
}  // namespace

std::uint16_t pack565(float r, float g, float b) {
  return static_cast<std::uint16_t>((quantise(r, 31) << 11) | (quantise(g, 63) << 5) | quantise(b, 31));
}

void unpack565(std::uint16_t c, float rgb[3]) {
  rgb[0] = static_cast<float>((c >> 11) & 31u) / 31.0f;
  rgb[1] = static_cast<float>((c >> 5) & 63u) / 63.0f;
  rgb[2] = static_cast<float>(c & 31u) / 31.0f;
}

}  // namespace rtlm::scenes
