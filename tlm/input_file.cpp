#include "tlm/input_file.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

#include "tlm/config.hpp"

namespace tlm {

namespace {

// What a non-regular file is, for the message. stat(), not open(): opening a FIFO for
// reading blocks until a writer appears.
const char* kind_of(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO (named pipe)";
  if (S_ISSOCK(m)) return "a socket";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  return "not a regular file";
}

std::string label(const std::string& what) { return what.empty() ? std::string() : what + ": "; }

}  // namespace

std::uint64_t check_input_file(const std::filesystem::path& path, const std::string& what) {
  if (path.empty()) throw ConfigError(fmt::format("{}no file named (empty path)", label(what)));
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int err = errno;
    throw ConfigError(fmt::format("{}cannot read '{}': {}", label(what), path.string(),
                                  err == ENOENT ? "no such file" : std::strerror(err)));
  }
  if (!S_ISREG(st.st_mode))
    throw ConfigError(fmt::format("{}'{}' is {}; a regular file is needed", label(what), path.string(),
                                  kind_of(st.st_mode)));
  return static_cast<std::uint64_t>(st.st_size);
}

void check_output_file(const std::filesystem::path& path, const std::string& what) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return;  // absent: fine
  if (S_ISLNK(st.st_mode) && ::stat(path.c_str(), &st) != 0) return;  // dangling link: replaced
  if (!S_ISREG(st.st_mode))
    throw ConfigError(fmt::format("{}cannot write '{}': it is {}; remove it or choose another --out",
                                  label(what), path.string(), kind_of(st.st_mode)));
}

std::string read_text_file(const std::filesystem::path& path, const std::string& what,
                           std::uint64_t max_bytes) {
  const std::uint64_t size = check_input_file(path, what);
  if (size > max_bytes)
    throw ConfigError(fmt::format("{}'{}' is {} bytes; the limit for this file is {} bytes", label(what),
                                  path.string(), size, max_bytes));
  std::string s, why;
  if (!read_regular_file(path, max_bytes, s, why))
    throw ConfigError(fmt::format("{}cannot read '{}': {}", label(what), path.string(), why));
  return s;
}

}  // namespace tlm
