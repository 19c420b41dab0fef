// scenes/image_io.hpp: check_image_chunks, the PNG chunk walk before any image library reads.
#include <algorithm>
#include <array>
#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "scenes/image_io.hpp"

namespace rtlm::scenes {

void check_image_chunks(const std::filesystem::path& path, const char* role, std::uint64_t file_bytes) {
  static constexpr std::array<unsigned char, 8> kSignature{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::ifstream f(path, std::ios::binary);
  std::array<unsigned char, 8> b{};
  if (!f.read(reinterpret_cast<char*>(b.data()), 8) || b != kSignature) return;  // not a PNG
  std::uint64_t at = 8;
  // Each chunk: 4-byte big-endian length, 4-byte type, the data, 4-byte CRC.
  while (at + 8 <= file_bytes) {
    f.seekg(static_cast<std::streamoff>(at));
    if (!f.read(reinterpret_cast<char*>(b.data()), 8)) return;  // the file changed: OIIO reports it
    const std::uint64_t length = (std::uint64_t{b[0]} << 24) | (std::uint64_t{b[1]} << 16) |
                                 (std::uint64_t{b[2]} << 8) | std::uint64_t{b[3]};
    std::string type;
    for (int i = 4; i < 8; ++i) {
      const unsigned char c = b[static_cast<std::size_t>(i)];
      type += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
    }
    // PNG (ISO/IEC 15948) limits a chunk to 2^31 - 1 bytes; the chunk must also fit in the file.
    if (length > 0x7fffffffu || at + 12 + length > file_bytes)
      throw std::runtime_error(fmt::format(
          "{} '{}': PNG chunk '{}' at byte {} declares {} bytes of data, but the {}-byte file has {} "
          "after its header: a truncated or corrupt file",
          role, path.string(), type, at, length, file_bytes, file_bytes - std::min(file_bytes, at + 8)));
    if (type == "IEND") return;
    at += 12 + length;
  }
}

}  // namespace rtlm::scenes
