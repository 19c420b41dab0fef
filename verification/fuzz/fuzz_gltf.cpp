// libFuzzer target: the glTF 2.0 loader (scenes::mpbr::load_gltf: its own checks of the JSON,
// the GLB chunks and the URIs, then tinygltf, then the accessor and node checks). The first
// byte picks the form: even, a .gltf (JSON); odd, a .glb. Bytes after "#bin\n" become b.bin
// beside it, the file a buffer URI "b.bin" names.
#include <cstddef>
#include <cstdint>

#include "scenes/mpbr/mesh.hpp"
#include "verification/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace rtlm;
  if (size == 0) return 0;
  const bool glb = (data[0] & 1) != 0;
  const auto [file, bin] =
      fuzz::split(std::string_view(reinterpret_cast<const char*>(data) + 1, size - 1), "#bin\n");
  fuzz::write_file("b.bin", bin);
  const auto path = fuzz::write_file(glb ? "m.glb" : "m.gltf", file);
  fuzz::run_loader([&] {
    const scenes::mpbr::Mesh m = scenes::mpbr::load_gltf(path);
    (void)m.bounds();
  });
  return 0;
}
