// libFuzzer target: the OBJ reader and its .mtl reader (scenes::mpbr::load_obj). The input is an
// OBJ file; bytes after a line "#mtl" become m.mtl beside it (an OBJ naming `mtllib m.mtl`
// reaches the material parser). Both are loaded leniently and with strict materials.
#include <cstddef>
#include <cstdint>

#include "scenes/mpbr/mesh.hpp"
#include "verification/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace rtlm;
  const auto [obj, mtl] =
      fuzz::split(std::string_view(reinterpret_cast<const char*>(data), size), "\n#mtl\n");
  const auto path = fuzz::write_file("m.obj", obj);
  fuzz::write_file("m.mtl", mtl);
  fuzz::run_loader([&] {
    const scenes::mpbr::Mesh m = scenes::mpbr::load_obj(path);
    (void)m.bounds();
  });
  fuzz::run_loader([&] { scenes::mpbr::load_obj(path, {.strict_materials = true}); });
  return 0;
}
