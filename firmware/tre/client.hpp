#pragma once
// The TRE client's image path (Minor et al. 2005, "TRE Client": "streaming image decompression
// and display"): it takes the compressed frame streams the server delivers, decodes them
// (codec.hpp) and writes each frame as out_dir/frame_NNNN.png, NNNN the stream header's frame
// number. This is the only path by which images leave the simulation.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "firmware/tre/codec.hpp"

namespace rtlm::tre {

class Client {
 public:
  // `out_dir` is created if missing; std::runtime_error naming it when that fails. With
  // write_png false the client only decodes (tests, golden checks that compare in memory).
  explicit Client(std::filesystem::path out_dir, bool write_png = true);

  // Decodes one frame stream and writes its PNG. std::runtime_error for a corrupt stream
  // (naming the byte offset) or an unwritable file (naming it).
  DecodedFrame receive(std::span<const std::uint8_t> stream);
  // The same, the stream read from simulated memory: `memory` is a memory whose first byte has
  // effective address memory_ea (CellSystem::memory(chip), memory_ea(chip)); the stream is the
  // `bytes` bytes at stream_ea (the compression SPE's mailbox value). std::out_of_range when
  // they are not inside the memory.
  DecodedFrame receive_from_memory(std::span<const std::uint8_t> memory, std::uint64_t memory_ea,
                                   std::uint64_t stream_ea, std::uint32_t bytes);

  static std::string frame_file_name(std::uint32_t frame);  // "frame_0007.png"
  const std::filesystem::path& out_dir() const { return dir_; }
  // Files written so far, in order.
  const std::vector<std::filesystem::path>& written() const { return written_; }
  std::uint64_t frames() const { return frames_; }
  std::uint64_t stream_bytes() const { return bytes_; }

 private:
  std::filesystem::path dir_;
  bool write_png_;
  std::vector<std::filesystem::path> written_;
  std::uint64_t frames_ = 0, bytes_ = 0;
};

}  // namespace rtlm::tre
