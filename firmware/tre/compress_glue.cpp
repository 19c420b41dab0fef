#include "firmware/tre/compress_glue.hpp"

#include <stdexcept>

namespace rtlm::tre {

tlm::Co<void> CompressionSpe::run() {
  (void)quality_;
  throw std::logic_error(spe_.name() + ": compression kernel not merged yet");
  co_return;
}

scenes::Image client_decode(std::span<const std::uint8_t>) { throw std::logic_error("client not merged yet"); }

}  // namespace rtlm::tre
