#pragma once
// TEMPORARY: the server's view of the compression SPE and the client until the codec merges.
#include <cstdint>
#include <span>

#include "models/cell/spe.hpp"
#include "scenes/image.hpp"
#include "tlm/coro.hpp"

namespace rtlm::tre {

inline constexpr std::uint32_t kCompressExit = 0;
inline constexpr std::uint32_t kCompressCmd = 1;

struct CompressJob {
  std::uint64_t accum_ea, stream_ea;
  std::uint32_t width, height, stream_capacity, quality, frame, pad[3];
};

inline std::uint64_t compress_stream_capacity(int w, int h) {
  return static_cast<std::uint64_t>(w) * static_cast<std::uint64_t>(h) * 4u + 65536u;
}

class CompressionSpe {
 public:
  CompressionSpe(cell::Spe& spe, std::uint32_t quality) : spe_(spe), quality_(quality) {}
  tlm::Co<void> run();

 private:
  cell::Spe& spe_;
  std::uint32_t quality_;
};

scenes::Image client_decode(std::span<const std::uint8_t> stream);

}  // namespace rtlm::tre
