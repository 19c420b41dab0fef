#pragma once
// Files the user names: checked before they are opened, so that a FIFO, a directory or a
// device never blocks or crashes a run, and an oversized file is refused before it is read.
//
//   check_input_file(path, what)   a regular file that exists; returns its size in bytes.
//                                  Refuses (ConfigError, exit 2) a missing path, a directory,
//                                  a FIFO, a socket or a device, naming `what` (the key or
//                                  option that pointed at it) and the path.
//   check_output_file(path, what)  a path a run may write: absent or a regular file. A FIFO
//                                  or device there would block or be clobbered: refused.
//   read_text_file(path, what, max_bytes)
//                                  the whole file, after check_input_file, refused above
//                                  max_bytes (the message gives the size and the limit).
//
// No state; safe from any thread.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <exception>
#include <filesystem>
#include <new>
#include <string>

#include "tlm/config.hpp"
#include "tlm/interrupt.hpp"

namespace tlm {

// Default cap for text inputs (configuration, keyframes, sidecars, targets): far above any
// real one, far below what would hurt the machine.
inline constexpr std::uint64_t kMaxTextFileBytes = std::uint64_t{64} << 20;

std::uint64_t check_input_file(const std::filesystem::path& path, const std::string& what);
void check_output_file(const std::filesystem::path& path, const std::string& what);
std::string read_text_file(const std::filesystem::path& path, const std::string& what,
                           std::uint64_t max_bytes = kMaxTextFileBytes);

// Reads a regular file whole into `out` (std::string or std::vector<unsigned char>): opened
// non-blocking (a FIFO swapped in after a stat() check cannot block the read), checked again
// with fstat(), refused above `limit` bytes. False with `why` on any problem; no exception.
template <typename Bytes>
bool read_regular_file(const std::filesystem::path& path, std::uint64_t limit, Bytes& out, std::string& why) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    why = std::strerror(errno);
    return false;
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    why = std::strerror(errno);
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    why = "not a regular file";
    return false;
  }
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > limit) {
    why = std::to_string(size) + " bytes, above the limit of " + std::to_string(limit) + " bytes";
    return false;
  }
  out.resize(static_cast<std::size_t>(size));
  std::size_t got = 0;
  while (got < out.size()) {
    const ssize_t r = ::read(fd, reinterpret_cast<char*>(out.data()) + got, out.size() - got);
    if (r < 0) {
      if (errno == EINTR) continue;
      why = std::strerror(errno);
      return false;
    }
    if (r == 0) break;  // shrank while read
    got += static_cast<std::size_t>(r);
  }
  out.resize(got);
  return true;
}

// Runs `load` for the file the parameter `key` names. Whatever goes wrong (a bad file, or the
// memory a hostile header made the loader ask for) becomes a ConfigError (exit 2) that names
// the key and the file: "mpbr.object.mesh = 'x.obj': x.obj:3: ...".
template <class F>
auto load_for_key(const std::string& key, const std::string& file, F&& load) -> decltype(load()) {
  try {
    return load();
  } catch (const Interrupted&) {
    throw;  // a stop request is not a fault of the file
  } catch (const std::bad_alloc&) {
    throw ConfigError(key + " = '" + file +
                      "': out of memory while loading it (the file declares more than this machine can hold)");
  } catch (const std::exception& e) {
    const std::string m = e.what();
    if (m.rfind(key, 0) == 0) throw ConfigError(m);  // already names the key
    throw ConfigError(key + " = '" + file + "': " + m);
  }
}

}  // namespace tlm
