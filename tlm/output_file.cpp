#include "tlm/output_file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <system_error>

namespace tlm {

std::filesystem::path partial_name(const std::filesystem::path& final) {
  std::filesystem::path p = final;
  p += ".tmp";
  return p;
}

void publish(const std::filesystem::path& partial, const std::filesystem::path& final) {
  std::error_code ec;
  std::filesystem::rename(partial, final, ec);
  if (ec)
    throw std::runtime_error("cannot rename '" + partial.string() + "' to '" + final.string() +
                             "': " + ec.message());
}

void write_file_whole(const std::filesystem::path& path, std::string_view content) {
  const std::filesystem::path tmp = partial_name(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr)
    throw std::runtime_error("cannot write '" + path.string() + "': cannot create '" +
                             tmp.string() + "': " + std::strerror(errno));
  const bool wrote = std::fwrite(content.data(), 1, content.size(), f) == content.size();
  const int write_errno = errno;
  const bool closed = std::fclose(f) == 0;
  if (!wrote || !closed) {
    const std::string why = std::strerror(wrote ? errno : write_errno);
    std::remove(tmp.c_str());
    throw std::runtime_error("error writing '" + path.string() + "': " + why);
  }
  publish(tmp, path);
}

}  // namespace tlm
