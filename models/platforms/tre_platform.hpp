#pragma once
#include "models/platforms/platform.hpp"

namespace rtlm {

// The `tre` platform (tre_platform.cpp): the Terrain Rendering Engine on the Cell model.
PlatformInfo tre_platform_info();

}  // namespace rtlm
