// libFuzzer target: image input (scenes::read_image through OpenImageIO, the background maps'
// and reference images' path) and the header check every image load makes before it
// allocates (scenes::check_image_header). The first 24 bytes are also read as a header's
// numbers (width, height, channels, bytes per value, file size, pixels held) for the check
// alone; the whole input is the image file (named by its magic bytes, see image_extension).
#include <cstddef>
#include <cstdint>
#include <cstring>

#include <OpenImageIO/imageio.h>

#include "scenes/image_io.hpp"
#include "verification/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  OIIO::attribute("threads", 1);          // one thread: a fuzzer process per core
  OIIO::attribute("try_all_readers", 0);  // the reader of the extension only (image_extension)
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace rtlm;
  const std::string_view file(reinterpret_cast<const char*>(data), size);
  if (size >= 24) {
    std::int32_t w, h, ch, bpv;
    std::uint32_t file_bytes, pixels;
    std::memcpy(&w, data, 4);
    std::memcpy(&h, data + 4, 4);
    std::memcpy(&ch, data + 8, 4);
    std::memcpy(&bpv, data + 12, 4);
    std::memcpy(&file_bytes, data + 16, 4);
    std::memcpy(&pixels, data + 20, 4);
    const char* format = (data[0] & 1) ? "png" : "openexr";
    fuzz::run_loader([&] {
      scenes::check_image_header("h.png", "fuzz", format, w, h, ch, static_cast<std::size_t>(bpv & 15),
                                 file_bytes, scenes::kMaxImagePixels, pixels & 0xffffff);
    });
  }
  const auto path = fuzz::write_file(std::string("i") + fuzz::image_extension(file), file);
  fuzz::run_loader([&] {
    const scenes::Image img = scenes::read_image(path);
    if (img.rgb.size() != img.pixels() * 3) fuzz::finding("nothing", "read_image: pixel data does not match the size");
  });
  OIIO::geterror();  // OpenImageIO keeps unread error text per thread: drop it
  return 0;
}
