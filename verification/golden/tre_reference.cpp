#include "verification/golden/tre_reference.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace rtlm::golden {

scenes::Image render_reference(const EmbreeHeightfield& hf, const scenes::Terrain& terrain,
                               const tre::View& view, const tre::ShadeParams& params,
                               float march_limit) {
  if (terrain.info.width != hf.info().width || terrain.info.height != hf.info().height ||
      terrain.texels.size() != static_cast<std::size_t>(terrain.info.width) *
                                   static_cast<std::size_t>(terrain.info.height))
    throw std::invalid_argument(
        fmt::format("render_reference: the terrain is {}x{} ({} texels) but the height "
                    "field was built from a {}x{} map",
                    terrain.info.width, terrain.info.height, terrain.texels.size(), hf.info().width,
                    hf.info().height));
  if (!(march_limit > 0.0f))
    throw std::invalid_argument(
        fmt::format("render_reference: march_limit = {} must be > 0", march_limit));
  if (view.width() <= 0 || view.height() <= 0)
    throw std::invalid_argument(
        fmt::format("render_reference: the view is {}x{} pixels", view.width(), view.height()));
  params.check();

  scenes::Image img;
  img.width = view.width();
  img.height = view.height();
  img.rgb.resize(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height) * 3);
  const glm::vec3 eye(view.eye());
  const auto fetch = [&](int x, int y) { return terrain.at(x, y); };
  for (int j = 0; j < img.height; ++j) {
    for (int i = 0; i < img.width; ++i) {
      const glm::vec3 dir(view.pixel_ray(i, j));
      tre::Rgb c;
      if (const auto hit = hf.intersect(eye, dir, march_limit)) {
        c = tre::shade_terrain(params, terrain.info, fetch,
                               tre::ShadeInput{eye, dir, hit->t, eye + hit->t * dir});
      } else {
        c = tre::shade_sky(params, eye, dir);
      }
      float* px = &img.rgb[(static_cast<std::size_t>(j) * static_cast<std::size_t>(img.width) +
                            static_cast<std::size_t>(i)) *
                           3];
      px[0] = c.r;
      px[1] = c.g;
      px[2] = c.b;
    }
  }
  return img;
}

}  // namespace rtlm::golden
