#pragma once
// An RGB image in host memory (row-major, 3 floats per pixel, display values in [0, 1]).
#include <vector>

namespace rtlm::scenes {

struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;
};

}  // namespace rtlm::scenes
