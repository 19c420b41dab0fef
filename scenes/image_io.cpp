// scenes/image_io.hpp: PNG output and image input through OpenImageIO.
#include "scenes/image_io.hpp"

#include <cmath>
#include <stdexcept>
#include <string_view>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include "tlm/input_file.hpp"
#include "tlm/output_file.hpp"

namespace rtlm::scenes {

void write_png(const std::filesystem::path& path, const Image& img) {
  if (img.empty() || img.rgb.size() != img.pixels() * 3)
    throw std::runtime_error(
        fmt::format("write_png '{}': image is empty or its pixel data does not match {}x{}",
                    path.string(), img.width, img.height));
  std::vector<unsigned char> px(img.rgb.size());
  for (std::size_t i = 0; i < px.size(); ++i) {
    if (std::isnan(img.rgb[i]))
      throw std::runtime_error(
          fmt::format("write_png '{}': pixel value {} is NaN", path.string(), i / 3));
    px[i] = quantize8(img.rgb[i]);
  }
  // PNG whatever the name says; written as PATH.tmp and renamed when whole (tlm/output_file.hpp).
  auto out = OIIO::ImageOutput::create("png");
  if (!out)
    throw std::runtime_error(fmt::format("write_png '{}': {}", path.string(), OIIO::geterror()));
  const std::filesystem::path partial = tlm::partial_name(path);
  OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::UINT8);
  if (!out->open(partial.string(), spec))
    throw std::runtime_error(
        fmt::format("write_png '{}': cannot open: {}", path.string(), out->geterror()));
  if (!out->write_image(OIIO::TypeDesc::UINT8, px.data()))
    throw std::runtime_error(
        fmt::format("write_png '{}': cannot write: {}", path.string(), out->geterror()));
  if (!out->close()) {
    std::error_code ec;
    std::filesystem::remove(partial, ec);
    throw std::runtime_error(
        fmt::format("write_png '{}': cannot close: {}", path.string(), out->geterror()));
  }
  tlm::publish(partial, path);
}

void check_image_header(const std::filesystem::path& path, const char* role, const char* format_name,
                        int width, int height, int channels, std::size_t bytes_per_value,
                        std::uint64_t file_bytes, std::uint64_t max_pixels, std::uint64_t pixels) {
  if (width <= 0 || height <= 0 || channels <= 0)
    throw std::runtime_error(fmt::format("{} '{}': the header declares {}x{} pixels of {} channel(s)", role,
                                         path.string(), width, height, channels));
  const auto w = static_cast<std::uint64_t>(width), h = static_cast<std::uint64_t>(height);
  const std::uint64_t held = pixels ? pixels : w * h;
  if (held > max_pixels)
    throw std::runtime_error(fmt::format(
        "{} '{}': the header declares {}x{} pixels ({} to hold); the limit is {} pixels", role,
        path.string(), width, height, held, max_pixels));
  if (std::string_view(format_name) == "png") {
    const double raw = static_cast<double>(h) *
                       (1.0 + static_cast<double>(w) * channels * static_cast<double>(bytes_per_value));
    const double most = kPngMaxExpansion * static_cast<double>(file_bytes) + 65536.0;
    if (raw > most)
      throw std::runtime_error(fmt::format(
          "{} '{}': the header declares {}x{} pixels of {} channel(s) ({:.0f} raw bytes), more than a "
          "{}-byte PNG can hold (deflate expands at most {:.0f}:1): a truncated or corrupt header",
          role, path.string(), width, height, channels, raw, file_bytes, kPngMaxExpansion));
  }
}

Image read_image(const std::filesystem::path& path) {
  const std::uint64_t bytes = tlm::check_input_file(path, "read_image");
  check_image_chunks(path, "read_image", bytes);
  auto in = OIIO::ImageInput::open(path.string());
  if (!in)
    throw std::runtime_error(fmt::format("read_image '{}': {}", path.string(), OIIO::geterror()));
  const OIIO::ImageSpec& spec = in->spec();
  check_image_header(path, "read_image", in->format_name(), spec.width, spec.height, spec.nchannels,
                     spec.format.size(), bytes);
  const int nc = spec.nchannels;
  if (nc != 1 && nc != 3 && nc != 4)
    throw std::runtime_error(fmt::format(
        "read_image '{}': {} channels; expected 1 (grey), 3 (RGB) or 4 (RGBA)", path.string(), nc));
  if (spec.width <= 0 || spec.height <= 0)
    throw std::runtime_error(
        fmt::format("read_image '{}': empty image {}x{}", path.string(), spec.width, spec.height));
  std::vector<float> px(static_cast<std::size_t>(spec.width) *
                        static_cast<std::size_t>(spec.height) * static_cast<std::size_t>(nc));
  if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, px.data()))
    throw std::runtime_error(
        fmt::format("read_image '{}': cannot read: {}", path.string(), in->geterror()));
  in->close();
  Image img(spec.width, spec.height);
  for (std::size_t i = 0; i < img.pixels(); ++i)
    for (int c = 0; c < 3; ++c)
      img.rgb[3 * i + static_cast<std::size_t>(c)] =
          px[i * static_cast<std::size_t>(nc) + static_cast<std::size_t>(nc == 1 ? 0 : c)];
  return img;
}

}  // namespace rtlm::scenes
