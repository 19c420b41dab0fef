#pragma once
// The plain reference renderer for the TRE: one ray per pixel through the pixel centre, no ray
// coherence and no multisampling, Embree for the first hit, the same shader as the ray kernel
// (firmware/tre/shader.hpp). Images of the simulated Cell are compared against it.
#include "firmware/tre/shader.hpp"
#include "firmware/tre/view.hpp"
#include "scenes/image.hpp"
#include "scenes/terrain/terrain.hpp"
#include "verification/golden/tre_embree.hpp"

namespace rtlm::golden {

// Renders view.width() x view.height() pixels; rays that hit nothing within march_limit (map
// units along the unit direction) get shade_sky. std::invalid_argument when the terrain is not
// the one `hf` was built from (different size), march_limit is not > 0, or params fail check().
scenes::Image render_reference(const EmbreeHeightfield& hf, const scenes::Terrain& terrain,
                               const tre::View& view, const tre::ShadeParams& params,
                               float march_limit);

}  // namespace rtlm::golden
