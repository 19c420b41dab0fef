#pragma once
// Shared by the fuzz targets (verification/fuzz/fuzz_*.cpp): a scratch folder for loaders that
// take a path, and the rule that decides what is a finding.
//
// A loader given hostile bytes may refuse them only with the exceptions its header documents
// (std::runtime_error and its tlm::ConfigError, which the CLI reports as exit 2; where
// documented, std::invalid_argument). Anything else is a finding: an ASan/UBSan report, a
// hang (-timeout), a huge allocation (-malloc_limit_mb, -rss_limit_mb), or any other exception
// (std::logic_error, std::length_error, nlohmann's json exceptions, std::bad_alloc, ...),
// which is printed and turned into abort() so that libFuzzer keeps the input.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <typeinfo>

namespace rtlm::fuzz {

// A folder of this process's own, removed at exit (parallel fuzzers do not share one).
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string t = std::string(tmp && *tmp ? tmp : "/tmp") + "/rtlm-fuzz-XXXXXX";
    if (!::mkdtemp(t.data())) {
      std::perror("mkdtemp");
      std::abort();
    }
    static std::filesystem::path keep = t;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(keep, ec);
    });
    return keep;
  }();
  return dir;
}

// Writes `bytes` to scratch_dir()/name and returns the path.
inline std::filesystem::path write_file(const std::string& name, std::string_view bytes) {
  const std::filesystem::path p = scratch_dir() / name;
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", p.c_str());
    std::abort();
  }
  return p;
}

inline bool verbose() {
  static const bool v = std::getenv("RTLM_FUZZ_VERBOSE") != nullptr;
  return v;
}

[[noreturn]] inline void finding(const char* kind, const char* what) {
  std::fprintf(stderr, "\nfuzz: a loader threw %s: %s\n", kind, what);
  std::abort();
}

// Runs `load`; the documented refusals are normal outcomes, anything else aborts.
template <bool AllowInvalidArgument = false, class F>
void run_loader(F&& load) {
  try {
    load();
  } catch (const std::runtime_error& e) {
    // a refusal: the CLI prints it and exits 2. RTLM_FUZZ_VERBOSE=1 shows it (seed checks).
    if (verbose()) std::fprintf(stderr, "refused: %s\n", e.what());
  } catch (const std::invalid_argument& e) {
    if (!AllowInvalidArgument) finding(typeid(e).name(), e.what());
    if (verbose()) std::fprintf(stderr, "refused: %s\n", e.what());
  } catch (const std::exception& e) {
    finding(typeid(e).name(), e.what());
  } catch (...) {
    finding("a non-std exception", "");
  }
}

// The extension OpenImageIO would find the reader for from the file's first bytes: with
// "try_all_readers" off (every target sets it) only the extension's reader runs, which is the
// same reader at a fraction of the cost of trying each of the library's formats.
inline const char* image_extension(std::string_view b) {
  auto starts = [&](std::string_view m) { return b.substr(0, m.size()) == m; };
  if (starts("II*") || starts("MM\0*")) return ".tif";
  if (starts("v/1\x01")) return ".exr";
  if (starts("#?")) return ".hdr";
  if (starts("\xff\xd8")) return ".jpg";
  if (starts("P") ) return ".pnm";
  if (starts("BM")) return ".bmp";
  return ".png";
}

// Splits `data` at the first `marker`: (before, after); after is empty without the marker.
inline std::pair<std::string_view, std::string_view> split(std::string_view data,
                                                           std::string_view marker) {
  const auto at = data.find(marker);
  if (at == std::string_view::npos) return {data, {}};
  return {data.substr(0, at), data.substr(at + marker.size())};
}

}  // namespace rtlm::fuzz
