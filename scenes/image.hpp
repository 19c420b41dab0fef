#pragma once
// An RGB image in host memory: row-major, 3 floats per pixel, (0, 0) the top-left pixel.
#include <vector>

namespace rtlm::scenes {

struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;
};

}  // namespace rtlm::scenes
