// tinygltf's implementation, compiled with the fuzz targets' instrumentation (instead of linking
// Debian's uninstrumented libtinygltf.so), so ASan and UBSan see its reads of hostile glTF files.
// No stb: scenes/mpbr/mesh.cpp installs its own image callback and never decodes an image.
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
