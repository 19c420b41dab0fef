// Host time of the procedural terrain generator (docs/tre-scenes.md):
//   bench_terrain [WIDTH HEIGHT [THREADS [SEED]]]     default 7455 8005 2 1, the TRE benchmark map
// Prints wall and CPU seconds, nanoseconds per texel and a checksum of the texels (FNV-1a), so a
// rerun shows both the time and that the map did not change.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <exception>
#include <string>

#include "scenes/terrain/fractal.hpp"

int main(int argc, char** argv) {
  try {
    rtlm::scenes::FractalParams p;
    p.width = 7455;  // the TRE paper's benchmark map (Minor et al. 2005)
    p.height = 8005;
    if (argc >= 3) {
      p.width = std::stoi(argv[1]);
      p.height = std::stoi(argv[2]);
    }
    if (argc >= 4) p.threads = std::stoi(argv[3]);
    if (argc >= 5) p.seed = std::stoull(argv[4]);
    const std::clock_t c0 = std::clock();
    const auto t0 = std::chrono::steady_clock::now();
    const rtlm::scenes::Terrain t = rtlm::scenes::generate_fractal(p);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    std::uint64_t h = 0xCBF29CE484222325ull;
    for (rtlm::scenes::Texel x : t.texels) h = (h ^ x) * 0x100000001B3ull;
    const double n = static_cast<double>(t.texels.size());
    std::printf(
        "%dx%d seed %llu, %d threads: wall %.2f s, cpu %.2f s, %.1f ns/texel wall, "
        "%.1f ns/texel cpu, %.0f MB, fnv1a %016llx\n",
        p.width, p.height, static_cast<unsigned long long>(p.seed), p.threads, wall, cpu,
        wall * 1e9 / n, cpu * 1e9 / n, static_cast<double>(t.bytes()) / 1e6,
        static_cast<unsigned long long>(h));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_terrain: %s\n", e.what());
    return 1;
  }
}
