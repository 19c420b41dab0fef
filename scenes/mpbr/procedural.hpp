#pragma once
// Built-in objects for the Mobile-PBR scenes that need no asset files: the demo's torus knot
// and the paper's RT-only case, four spheres of different materials (Sec. V: "RT-only" renders
// of spheres with reflection, refraction and shadow). Object frame: +y up, +z front, resting on
// y = 0, as the Table II meshes (placement.hpp).
#include <string>

#include "scenes/mpbr/mesh.hpp"

namespace rtlm::scenes::mpbr {

// A (p, q) torus knot tube: `segments` along the knot, `sides` around the tube. Material: red
// glossy plastic with a weak mirror term.
Mesh torus_knot(int p = 2, int q = 3, int segments = 192, int sides = 12);

// Four UV spheres in a row (`rings` x 2 rings segments each): diffuse white, mirror, glass
// (refractive index 1.5) and blue plastic, one material each.
Mesh four_spheres(int rings = 16);

// "builtin:torus-knot" / "builtin:spheres" -> the mesh; std::runtime_error listing the names
// for anything else starting with "builtin:".
Mesh builtin_object(const std::string& name);
bool is_builtin_object(const std::string& name);

}  // namespace rtlm::scenes::mpbr
