// firmware/tre/client.hpp: decoding the server's frame streams into PNG files.
#include "firmware/tre/client.hpp"

#include <stdexcept>
#include <system_error>

#include <fmt/format.h>

#include "scenes/image_io.hpp"

namespace rtlm::tre {

Client::Client(std::filesystem::path out_dir, bool write_png)
    : dir_(std::move(out_dir)), write_png_(write_png) {
  if (!write_png_) return;
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec || !std::filesystem::is_directory(dir_))
    throw std::runtime_error(fmt::format("TRE client: cannot create output directory '{}': {}",
                                         dir_.string(), ec ? ec.message() : "not a directory"));
}

std::string Client::frame_file_name(std::uint32_t frame) {
  return fmt::format("frame_{:04d}.png", frame);
}

DecodedFrame Client::receive(std::span<const std::uint8_t> stream) {
  DecodedFrame d = decode_frame(stream);
  if (write_png_) {
    const std::filesystem::path p = dir_ / frame_file_name(d.header.frame);
    scenes::write_png(p, d.image);
    written_.push_back(p);
  }
  ++frames_;
  bytes_ += stream.size();
  return d;
}

DecodedFrame Client::receive_from_memory(std::span<const std::uint8_t> memory,
                                         std::uint64_t memory_ea, std::uint64_t stream_ea,
                                         std::uint32_t bytes) {
  if (stream_ea < memory_ea || stream_ea - memory_ea > memory.size() ||
      bytes > memory.size() - (stream_ea - memory_ea))
    throw std::out_of_range(
        fmt::format("TRE client: stream [0x{:x}, +{}) is outside memory [0x{:x}, +{})", stream_ea,
                    bytes, memory_ea, memory.size()));
  return receive(memory.subspan(static_cast<std::size_t>(stream_ea - memory_ea), bytes));
}

}  // namespace rtlm::tre
