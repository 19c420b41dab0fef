#pragma once
// Mobile-PBR's virtual objects: triangle meshes with the material fields the PE's shading uses
// (refractive index, albedo weights, diffuse colour, specular colour and exponent; Mobile-PBR
// JSSC 2025 Sec. II-A, Fig. 19: reflection, refraction and shadow), loaded from OBJ (own
// parser, minimal .mtl) or glTF 2.0 (tinygltf). docs/mpbr-scenes.md gives the mapping of each
// format's material model onto these fields.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace rtlm::scenes::mpbr {

// One surface material, in the fields of a Whitted-style ray tracer's shading.
struct Material {
  std::string name = "default";
  glm::vec3 diffuse{0.8f, 0.8f, 0.8f};   // Lambertian colour (linear RGB)
  glm::vec3 specular{0.0f, 0.0f, 0.0f};  // Phong highlight colour (linear RGB)
  float specular_exponent = 1.0f;        // Phong exponent, >= 1
  float refractive_index = 1.0f;         // of the object's interior (1: no bending)
  float reflectivity = 0.0f;             // weight of the mirror-reflection ray, [0, 1]
  float transmission = 0.0f;             // weight of the refraction ray, [0, 1]
  float opacity = 1.0f;                  // coverage (OBJ d, glTF alpha), [0, 1]

  // The four shading weights (diffuse, specular, reflection, refraction) the PE multiplies
  // its terms by: diffuse (1 - reflectivity)(1 - transmission), specular 1 (the colour carries
  // the strength), reflection = reflectivity, refraction = transmission.
  glm::vec4 albedo() const;
};

struct Bounds {
  glm::vec3 lo{0.0f}, hi{0.0f};
  bool empty = true;
  glm::vec3 size() const { return hi - lo; }
  glm::vec3 center() const { return 0.5f * (lo + hi); }
};

// A triangle mesh; material_of[i] indexes materials for triangle i. There is always at least
// one material.
struct Mesh {
  std::vector<glm::vec3> positions;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<std::uint16_t> material_of;
  std::vector<Material> materials{Material{}};
  // What the loader tolerated (a missing .mtl file, an unknown usemtl name, a non-triangle
  // glTF primitive skipped), one line each naming the file and line or key.
  std::vector<std::string> warnings;

  std::size_t triangle_count() const { return triangles.size(); }
  // Bounds of the vertices the triangles use (empty for a mesh without triangles).
  Bounds bounds() const;
};

struct ObjOptions {
  // When true a missing mtllib file or an unknown usemtl name is an error; when false (the
  // default: several of the Table II meshes name .mtl files they do not ship) the default
  // material is used and a warning recorded in Mesh::warnings.
  bool strict_materials = false;
};

// Both loaders take user files as hostile: a path that is missing or not a regular file
// (directory, FIFO, socket, device) is refused by tlm::check_input_file before anything is
// opened (tlm::ConfigError); an .obj, .gltf or .glb above 1 GiB is refused before it is read; a
// file that yields no triangles, or only zero-area ones, is an error naming the file; tokens
// quoted in messages are clipped to 40 characters. At most 100 million vertices and triangles.

// Wavefront OBJ: `v x y z [w]` (or `v x y z r g b`, colours ignored), `f` with `i`, `i/t`,
// `i//n`, `i/t/n` vertex forms, negative (relative) indices, polygons fan-triangulated from
// their first vertex, `usemtl` / `mtllib` (several files per line, relative to the OBJ's folder
// and confined to it). Lines end at LF, CRLF or CR. Other statements of the OBJ specification
// (vt, vn, o, g, s, l, p, curves, ...) are accepted and not used; vt/vn indices are
// range-checked. .mtl statements read: newmtl, Kd, Ks, Ns, Ni, d, Tr, illum (others ignored).
// Throws std::runtime_error naming the file and line: malformed or non-finite number, too few
// vertices in a face, an index of 0 or out of range, more than 65536 materials; naming the file:
// no triangles (with the counts of vertex, face and not-understood lines). Tolerated, one
// warning each in Mesh::warnings: an mtllib that is missing, not a regular file, above 64 MiB
// or outside the OBJ's folder (an error with strict_materials); unknown usemtl names; lines
// not understood (the count and the first); degenerate triangles (counted, kept).
Mesh load_obj(const std::filesystem::path& path, const ObjOptions& opt = {});

// glTF 2.0 (.gltf with external or data-URI buffers, or .glb) through tinygltf: every
// triangle primitive (mode TRIANGLES, strips and fans converted) of every node of the default
// scene (or scene 0, or all root meshes when there is no scene), positions transformed by the
// node hierarchy's matrices. Before tinygltf runs, the JSON's indices, offsets, lengths and
// counts are checked (negative, fractional or absurd values refused, not wrapped; nesting
// deeper than 64 refused), the GLB chunks checked against the file, and every buffer and image
// URI resolved: it must stay inside the glTF's folder (no absolute paths, URLs or '..' or
// links leading out) and name a regular file; a buffer file is read only up to 2 GiB (4 GiB
// for all), images are never read or decoded. After it: every bufferView within its buffer,
// every accessor within its bufferView. Throws std::runtime_error naming the file and the
// object (buffer / bufferView / accessor / mesh and primitive / node index) and the problem:
// tinygltf's error, a primitive without POSITION, an index out of range, a non-float or
// non-finite position, a node cycle or a hierarchy expanding beyond a million node instances,
// no triangle primitives.
Mesh load_gltf(const std::filesystem::path& path);

// By extension (case-insensitive): .obj -> load_obj, .gltf/.glb -> load_gltf; anything else is
// a std::runtime_error naming the file and the extensions known.
Mesh load_mesh(const std::filesystem::path& path);

// Finds `name`: an absolute path is used as it is; a relative one is tried under each folder
// of `search` in order (the current directory is not searched unless listed). Throws
// std::runtime_error listing every path tried when none exists.
std::filesystem::path find_asset(const std::string& name,
                                 const std::vector<std::filesystem::path>& search);

// The repository's own asset folder, scenes/data/models (the eleven Table II meshes, see its
// README.md): searched after every --assets folder, so the built-in mesh scenes run with no
// option. The path is the source tree rtlm was built from.
std::filesystem::path builtin_models_dir();

}  // namespace rtlm::scenes::mpbr
