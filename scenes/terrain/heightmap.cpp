#include "scenes/terrain/heightmap.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "scenes/image_io.hpp"
#include "scenes/terrain/fractal.hpp"
#include "tlm/input_file.hpp"
#include "tlm/interrupt.hpp"

namespace rtlm::scenes {

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw std::runtime_error(fmt::format("heightmap '{}': {}", file, what));
}

std::unique_ptr<OIIO::ImageInput> open_image(const std::string& file, const char* role) {
  if (file.empty()) fail(file, fmt::format("no {} file named", role));
  std::uint64_t bytes = 0;
  try {
    bytes = tlm::check_input_file(file, std::string(role) + " image");
  } catch (const std::exception& e) {
    fail(file, e.what());
  }
  try {
    check_image_chunks(file, fmt::format("{} image", role).c_str(), bytes);
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("heightmap {}", e.what()));
  }
  auto in = OIIO::ImageInput::open(file);
  if (!in) fail(file, fmt::format("cannot read the {} image: {}", role, OIIO::geterror()));
  const OIIO::ImageSpec& s = in->spec();
  if (s.depth > 1)
    fail(file, fmt::format("{} image is a volume (depth {}), not a 2-D image", role, s.depth));
  // The whole image's header against the file's size (PNG) before anything is decoded; the
  // texels held (the crop) are checked by the caller.
  try {
    check_image_header(file, fmt::format("{} image", role).c_str(), in->format_name(), s.width, s.height, s.nchannels, s.format.size(),
                       bytes, std::numeric_limits<std::uint64_t>::max());
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("heightmap {}", e.what()));
  }
  return in;
}

// Reads rows [y0, y1) and channels [0, nch) as `type`, keeping columns [x0, x1): a bounded
// number of rows at a time, so memory stays near the window's size.
template <class T>
std::vector<T> read_window(OIIO::ImageInput& in, const std::string& file, int x0, int x1, int y0,
                           int y1, int nch, OIIO::TypeDesc type) {
  const OIIO::ImageSpec& s = in.spec();
  const auto row_values = static_cast<std::size_t>(s.width) * static_cast<std::size_t>(nch);
  const int chunk =
      static_cast<int>(std::max<std::size_t>(1, (std::size_t{4} << 20) / (row_values * sizeof(T))));
  std::vector<T> buf(row_values * static_cast<std::size_t>(std::min(chunk, y1 - y0)));
  const auto out_row = static_cast<std::size_t>(x1 - x0) * static_cast<std::size_t>(nch);
  std::vector<T> out(out_row * static_cast<std::size_t>(y1 - y0));
  for (int y = y0; y < y1; y += chunk) {
    tlm::checkpoint("reading the heightmap",
                    static_cast<double>(y - y0) / static_cast<double>(y1 - y0));
    const int ye = std::min(y1, y + chunk);
    if (!in.read_scanlines(0, 0, s.y + y, s.y + ye, s.z, 0, nch, type, buf.data()))
      fail(file, fmt::format("reading rows {}..{}: {}", y, ye - 1, in.geterror()));
    for (int r = y; r < ye; ++r) {
      const T* src = buf.data() + static_cast<std::size_t>(r - y) * row_values +
                     static_cast<std::size_t>(x0) * static_cast<std::size_t>(nch);
      std::copy(
          src, src + out_row,
          out.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(r - y0) * out_row));
    }
  }
  return out;
}

// Heights of the window [x0, x1) x [y0, y1) in 16-bit units, by the image's pixel type.
std::vector<std::uint16_t> read_heights(OIIO::ImageInput& in, const std::string& file, double scale,
                                        int x0, int x1, int y0, int y1) {
  const OIIO::TypeDesc f = in.spec().format;
  if (f == OIIO::TypeDesc::UINT16)
    return read_window<std::uint16_t>(in, file, x0, x1, y0, y1, 1, f);
  if (f == OIIO::TypeDesc::UINT8) {
    const auto v8 = read_window<std::uint8_t>(in, file, x0, x1, y0, y1, 1, f);
    std::vector<std::uint16_t> v(v8.size());
    for (std::size_t i = 0; i < v8.size(); ++i) v[i] = static_cast<std::uint16_t>(v8[i] * 257u);
    return v;
  }
  if (f == OIIO::TypeDesc::HALF || f == OIIO::TypeDesc::FLOAT || f == OIIO::TypeDesc::DOUBLE) {
    const auto m = read_window<double>(in, file, x0, x1, y0, y1, 1, OIIO::TypeDesc::DOUBLE);
    std::vector<std::uint16_t> v(m.size());
    const int w = x1 - x0;
    for (std::size_t i = 0; i < m.size(); ++i) {
      const double u = std::round(m[i] / scale);
      if (!std::isfinite(m[i]) || u < 0.0 || u > 65535.0) {
        const int x = x0 + static_cast<int>(i % static_cast<std::size_t>(w));
        const int y = y0 + static_cast<int>(i / static_cast<std::size_t>(w));
        fail(file, fmt::format("pixel ({}, {}) holds {} m, outside the 16-bit range [0, {}] m at "
                               "height_scale_m = {}",
                               x, y, m[i], 65535.0 * scale, scale));
      }
      v[i] = static_cast<std::uint16_t>(u);
    }
    return v;
  }
  fail(file, fmt::format("pixel type {} is not supported (use 8- or 16-bit unsigned, or float "
                         "metres)",
                         f.c_str()));
}

}  // namespace

Terrain load_heightmap(const HeightmapParams& p) {
  const std::string& file = p.height_file;
  if (!std::isfinite(p.spacing_m) || p.spacing_m <= 0.0)
    fail(file, fmt::format("spacing_m = {} must be finite and > 0", p.spacing_m));
  if (!std::isfinite(p.height_scale_m) || p.height_scale_m <= 0.0)
    fail(file, fmt::format("height_scale_m = {} must be finite and > 0", p.height_scale_m));
  if (std::isnan(p.water_level_m) || std::isnan(p.snow_line_m))
    fail(file, "water_level_m and snow_line_m must not be NaN");

  auto in = open_image(file, "height");
  const OIIO::ImageSpec& spec = in->spec();
  const int W = spec.width, H = spec.height;
  if (spec.nchannels != 1)
    fail(file, fmt::format("height image has {} channels; it must be greyscale (1 channel)",
                           spec.nchannels));
  if (W < 4 || H < 4)
    fail(file, fmt::format("height image is {}x{}; the TRE needs at least 4x4", W, H));
  Window c = p.crop.whole() ? Window{0, 0, W, H} : p.crop;
  if (c.w < 4 || c.h < 4 || c.x < 0 || c.y < 0 || static_cast<long long>(c.x) + c.w > W ||
      static_cast<long long>(c.y) + c.h > H)
    fail(file, fmt::format("crop window x={} y={} w={} h={} is not a window of at least 4x4 "
                           "texels inside the {}x{} image",
                           c.x, c.y, c.w, c.h, W, H));

  // The crop plus a one-texel border where the image has one (for the palette's slopes).
  const int ex0 = std::max(0, c.x - 1), ex1 = std::min(W, c.x + c.w + 1);
  const int ey0 = std::max(0, c.y - 1), ey1 = std::min(H, c.y + c.h + 1);
  const std::uint64_t held = static_cast<std::uint64_t>(ex1 - ex0) * static_cast<std::uint64_t>(ey1 - ey0);
  if (held > kMaxHeightmapTexels)
    fail(file, fmt::format("the {}x{} texels to load (crop {}x{} of the {}x{} image) exceed the limit of {} "
                           "texels; crop it with tre.map.crop.x/y/w/h",
                           ex1 - ex0, ey1 - ey0, c.w, c.h, W, H, kMaxHeightmapTexels));
  const auto units = read_heights(*in, file, p.height_scale_m, ex0, ex1, ey0, ey1);
  in->close();
  const int ew = ex1 - ex0;
  auto u_at = [&](int x, int y) {
    return units[static_cast<std::size_t>(y - ey0) * static_cast<std::size_t>(ew) +
                 static_cast<std::size_t>(x - ex0)];
  };

  std::vector<float> rgb;
  if (!p.colour_file.empty()) {
    auto cin = open_image(p.colour_file, "colour");
    const OIIO::ImageSpec& cs = cin->spec();
    if (cs.width != W || cs.height != H)
      fail(p.colour_file, fmt::format("colour image is {}x{} but the height image '{}' is {}x{}",
                                      cs.width, cs.height, file, W, H));
    if (cs.nchannels < 3)
      fail(p.colour_file,
           fmt::format("colour image has {} channel(s); it needs RGB or RGBA", cs.nchannels));
    rgb = read_window<float>(*cin, p.colour_file, c.x, c.x + c.w, c.y, c.y + c.h, 3,
                             OIIO::TypeDesc::FLOAT);
  }

  Terrain t;
  t.info.width = c.w;
  t.info.height = c.h;
  t.info.spacing_m = p.spacing_m;
  t.info.height_scale_m = p.height_scale_m;
  t.info.crop = p.crop.whole() ? Window{} : c;
  t.info.source_width = W;
  t.info.source_height = H;
  t.info.source = file;
  t.texels.resize(static_cast<std::size_t>(c.w) * static_cast<std::size_t>(c.h));
  for (int y = c.y; y < c.y + c.h; ++y) {
    tlm::checkpoint("colouring the heightmap", static_cast<double>(y - c.y) / c.h);
    for (int x = c.x; x < c.x + c.w; ++x) {
      const std::uint16_t h = u_at(x, y);
      const std::size_t k = static_cast<std::size_t>(y - c.y) * static_cast<std::size_t>(c.w) +
                            static_cast<std::size_t>(x - c.x);
      std::uint16_t colour;
      if (!rgb.empty()) {
        colour = pack565(rgb[3 * k], rgb[3 * k + 1], rgb[3 * k + 2]);
      } else {
        // Central differences, one-sided at the image's edge (not the crop's).
        const int xl = std::max(0, x - 1), xr = std::min(W - 1, x + 1);
        const int yu = std::max(0, y - 1), yd = std::min(H - 1, y + 1);
        const double gx =
            (u_at(xr, y) - u_at(xl, y)) * p.height_scale_m / ((xr - xl) * p.spacing_m);
        const double gy =
            (u_at(x, yd) - u_at(x, yu)) * p.height_scale_m / ((yd - yu) * p.spacing_m);
        colour = terrain_colour(h * p.height_scale_m, std::sqrt(gx * gx + gy * gy), p.water_level_m,
                                p.snow_line_m, palette_variation(x * p.spacing_m, y * p.spacing_m));
      }
      t.texels[k] = make_texel(h, colour);
    }
  }
  return t;
}

HeightmapParams read_heightmap_sidecar(const std::string& json_file) {
  std::string text;
  try {
    text = tlm::read_text_file(json_file, "heightmap sidecar");
  } catch (const std::exception& e) {
    throw std::runtime_error(e.what());
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(fmt::format("heightmap sidecar '{}': {}", json_file, e.what()));
  }
  if (!j.is_object())
    throw std::runtime_error(
        fmt::format("heightmap sidecar '{}': top level must be an object", json_file));
  const std::filesystem::path dir = std::filesystem::path(json_file).parent_path();
  auto need = [&](const char* key) -> const nlohmann::json& {
    if (!j.contains(key))
      throw std::runtime_error(
          fmt::format("heightmap sidecar '{}': missing key '{}'", json_file, key));
    return j[key];
  };
  auto number = [&](const char* key) {
    const auto& v = need(key);
    if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() <= 0.0)
      throw std::runtime_error(fmt::format(
          "heightmap sidecar '{}': '{}' must be a number > 0, got {}", json_file, key, v.dump()));
    return v.get<double>();
  };
  auto file = [&](const char* key) {
    const auto& v = need(key);
    if (!v.is_string() || v.get<std::string>().empty())
      throw std::runtime_error(fmt::format(
          "heightmap sidecar '{}': '{}' must be a file name, got {}", json_file, key, v.dump()));
    return (dir / v.get<std::string>()).string();
  };
  HeightmapParams p;
  p.height_file = file("height_file");
  if (j.contains("colour_file")) p.colour_file = file("colour_file");
  p.spacing_m = number("spacing_m");
  p.height_scale_m = number("height_scale_m");
  return p;
}

}  // namespace rtlm::scenes
