// Unit tests of the Mobile-PBR objects: the OBJ parser (every face-vertex form, negative
// indices, fan triangulation, .mtl materials, every error path naming file and line), the glTF
// loader on a .gltf + .bin written here by hand (node transforms, indexed and strip
// primitives, metallic-roughness, KHR_materials_ior / KHR_materials_transmission, errors),
// load_mesh / find_asset, the Table II meshes of shared/data/models (triangle counts against
// the README's table and published.json), and the canonical placement (inside the view, on the
// floor, facing the camera, the requested share).
#include "scenes/mpbr/mesh.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <glm/geometric.hpp>

#include "scenes/mpbr/background.hpp"
#include "scenes/mpbr/placement.hpp"
#include "verification/support/expect_error.hpp"

namespace {

using namespace rtlm::scenes::mpbr;
using rtlm::testing::expect_error;
namespace fs = std::filesystem;

fs::path out_dir(const std::string& name) {
  fs::path d = fs::path(RTLM_BINARY_DIR) / "test_output" / "mpbr_mesh" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream o(p, std::ios::binary);
  o << s;
}

// ---- OBJ -----------------------------------------------------------------------------------

TEST(MpbrObj, FaceFormsNegativeIndicesAndFans) {
  const fs::path d = out_dir("forms");
  write_text(d / "a.obj",
             "# comment\n"
             "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 1.5 0 # trailing comment\n"
             "vt 0 0\nvt 1 0\nvt 1 1\n"
             "vn 0 0 1\n"
             "f 1 2 3\n"
             "f 1/1 3/2 4/3\n"
             "f 1//1 2//1 3//1\n"
             "f 1/1/1 2/2/1 3/3/1\n"
             "f -5 -4 -3 -2\n"  // quad with relative indices: 1 2 3 4
             "f 1 2 3 5 4\n"    // pentagon
             "v 2 2 2 2\n"      // homogeneous w
             "f -1 1 2\n");
  const Mesh m = load_obj(d / "a.obj");
  ASSERT_EQ(m.positions.size(), 6u);
  EXPECT_EQ(m.positions[5], glm::vec3(1, 1, 1));
  ASSERT_EQ(m.triangle_count(), 4u + 2u + 3u + 1u);
  using T = std::array<std::uint32_t, 3>;
  EXPECT_EQ(m.triangles[1], (T{0, 2, 3}));
  EXPECT_EQ(m.triangles[4], (T{0, 1, 2}));
  EXPECT_EQ(m.triangles[5], (T{0, 2, 3}));
  EXPECT_EQ(m.triangles[6], (T{0, 1, 2}));
  EXPECT_EQ(m.triangles[7], (T{0, 2, 4}));
  EXPECT_EQ(m.triangles[8], (T{0, 4, 3}));
  EXPECT_EQ(m.triangles[9], (T{5, 0, 1}));
  EXPECT_EQ(m.material_of.size(), m.triangle_count());
  ASSERT_EQ(m.materials.size(), 1u);
  const Bounds b = m.bounds();
  EXPECT_EQ(b.lo, glm::vec3(0, 0, 0));
  EXPECT_EQ(b.hi, glm::vec3(1, 1.5f, 1));
  EXPECT_TRUE(m.warnings.empty());
}

TEST(MpbrObj, CrlfLinesAndTabs) {
  const fs::path d = out_dir("crlf");
  write_text(d / "a.obj", "v 0 0 0\r\nv\t1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\nf 1 2 x\r\n");
  expect_error<std::runtime_error>([&] { load_obj(d / "a.obj"); }, {"a.obj:5"});
  write_text(d / "b.obj", "v 0 0 0\r\nv\t1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n");
  EXPECT_EQ(load_obj(d / "b.obj").triangle_count(), 1u);
}

TEST(MpbrObj, MaterialsFromMtl) {
  const fs::path d = out_dir("mtl");
  write_text(d / "m.mtl",
             "newmtl red\nKd 0.8 0.1 0.1\nKs 0.5 0.5 0.5\nNs 64\nNi 1.0\nillum 2\n"
             "newmtl glass\nKd 0.2\nKs 0.9 0.9 0.9\nNs 500\nNi 1.5\nd 0.25\nillum 7\n"
             "newmtl tr\nTr 0.75\nmap_Kd ignored.png\nKa 1 1 1\n");
  write_text(d / "a.obj",
             "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
             "f 1 2 3\nusemtl red\nf 1 2 3\nusemtl glass\nf 1 2 3\nf 3 2 1\nusemtl tr\nf 1 2 3\n");
  const Mesh m = load_obj(d / "a.obj");
  ASSERT_EQ(m.materials.size(), 4u);
  EXPECT_EQ(m.material_of, (std::vector<std::uint16_t>{0, 1, 2, 2, 3}));
  const Material& red = m.materials[1];
  EXPECT_EQ(red.name, "red");
  EXPECT_EQ(red.diffuse, glm::vec3(0.8f, 0.1f, 0.1f));
  EXPECT_EQ(red.specular_exponent, 64.0f);
  EXPECT_EQ(red.reflectivity, 0.0f);  // illum 2: no ray-traced reflection
  const Material& glass = m.materials[2];
  EXPECT_EQ(glass.diffuse, glm::vec3(0.2f));  // "Kd r" alone is grey
  EXPECT_FLOAT_EQ(glass.refractive_index, 1.5f);
  EXPECT_FLOAT_EQ(glass.opacity, 0.25f);
  EXPECT_FLOAT_EQ(glass.transmission, 0.75f);
  EXPECT_FLOAT_EQ(glass.reflectivity, 0.9f);  // illum 7: reflection with Ks's strength
  const glm::vec4 w = glass.albedo();
  EXPECT_FLOAT_EQ(w[0], (1 - 0.9f) * (1 - 0.75f));
  EXPECT_FLOAT_EQ(w[2], 0.9f);
  EXPECT_FLOAT_EQ(w[3], 0.75f);
  EXPECT_FLOAT_EQ(m.materials[3].transmission, 0.75f);
}

TEST(MpbrObj, MissingMaterialsWarnOrFail) {
  const fs::path d = out_dir("missing_mtl");
  write_text(d / "a.obj", "mtllib nothere.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl x\nf 1 2 3\n");
  const Mesh m = load_obj(d / "a.obj");
  ASSERT_EQ(m.warnings.size(), 2u);
  EXPECT_NE(m.warnings[0].find("nothere.mtl"), std::string::npos);
  EXPECT_NE(m.warnings[0].find("a.obj:1"), std::string::npos);
  EXPECT_NE(m.warnings[1].find("a.obj:5"), std::string::npos);
  EXPECT_EQ(m.material_of[0], 0);
  ObjOptions strict;
  strict.strict_materials = true;
  expect_error<std::runtime_error>([&] { load_obj(d / "a.obj", strict); },
                                   {"a.obj:1", "nothere.mtl"});
}

TEST(MpbrObj, ErrorsNameFileAndLine) {
  const fs::path d = out_dir("errors");
  struct Case {
    const char* text;
    std::string line, what;
  };
  const std::vector<Case> cases{
      {"v 0 0 0\nv 1 0 0\nf 1 2 0\n", ":3", "index 0"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 4\n", ":4", "out of range"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 -4\n", ":4", "out of range"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1/2 2 3\n", ":4", "texture coordinate index 2"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1//1 2 3\n", ":4", "normal index 1"},
      {"v 0 0 0\nv 1 0 0\nf 1 2\n", ":3", "at least 3"},
      {"v 0 zero 0\n", ":1", "'zero' is not a finite number"},
      {"v 0 0\n", ":1", "needs x y z"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 x\n", ":4", "'x' is not an integer"},
      {"v 1e999 0 0\n", ":1", "not a finite number"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path f = d / ("e" + std::to_string(i) + ".obj");
    write_text(f, cases[i].text);
    expect_error<std::runtime_error>([&] { load_obj(f); },
                                     {f.filename().string() + cases[i].line, cases[i].what});
  }
  write_text(d / "bad.mtl", "newmtl a\nNi -1\n");
  write_text(d / "m.obj", "mtllib bad.mtl\n");
  expect_error<std::runtime_error>([&] { load_obj(d / "m.obj"); }, {"bad.mtl:2", "Ni"});
  write_text(d / "bad2.mtl", "Kd 1 1 1\n");
  write_text(d / "m2.obj", "mtllib bad2.mtl\n");
  expect_error<std::runtime_error>([&] { load_obj(d / "m2.obj"); }, {"bad2.mtl:1", "newmtl"});
  expect_error<std::runtime_error>([&] { load_obj(d / "none.obj"); }, {"none.obj", "cannot open"});
}

// ---- glTF ----------------------------------------------------------------------------------

// A quad (4 vertices, 6 uint16 indices) in tri.bin, two nodes (parent translation, child
// scale), a third root node with a matrix drawing the same vertices as a strip, two materials.
nlohmann::json gltf_json(bool external_buffer);

// The 60-byte buffer: 4 float3 positions, 6 uint16 indices (the last one 9 when `bad`).
std::string gltf_bin(bool bad) {
  const float pos[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  std::uint16_t idx[6] = {0, 1, 2, 0, 2, 3};
  if (bad) idx[5] = 9;  // out of range
  std::string bin(60, '\0');
  std::memcpy(bin.data(), pos, 48);
  std::memcpy(bin.data() + 48, idx, 12);
  return bin;
}

void write_gltf(const fs::path& dir, const std::string& extra_index = "") {
  write_text(dir / "tri.bin", gltf_bin(!extra_index.empty()));
  write_text(dir / "scene.gltf", gltf_json(true).dump(1));
}

nlohmann::json gltf_json(bool external_buffer) {
  nlohmann::json j = {
      {"asset", {{"version", "2.0"}}},
      {"extensionsUsed", {"KHR_materials_ior", "KHR_materials_transmission"}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0, 2}}}}},
      {"nodes",
       {{{"translation", {1, 2, 3}}, {"children", {1}}},
        {{"scale", {2, 2, 2}}, {"mesh", 0}},
        {{"matrix", {0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 5, 0, 0, 1}}, {"mesh", 1}}}},
      {"meshes",
       {{{"primitives",
          {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}, {"material", 0}, {"mode", 4}}}}},
        {{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"material", 1}, {"mode", 5}}}}}}},
      {"materials",
       {{{"name", "glass"},
         {"pbrMetallicRoughness",
          {{"baseColorFactor", {0.9, 0.8, 0.7, 1.0}},
           {"metallicFactor", 0.0},
           {"roughnessFactor", 0.0}}},
         {"extensions",
          {{"KHR_materials_ior", {{"ior", 1.33}}},
           {"KHR_materials_transmission", {{"transmissionFactor", 0.9}}}}}},
        {{"name", "metal"},
         {"pbrMetallicRoughness",
          {{"baseColorFactor", {1.0, 0.5, 0.2, 1.0}},
           {"metallicFactor", 1.0},
           {"roughnessFactor", 0.5}}}}}},
      {"accessors",
       {{{"bufferView", 0},
         {"componentType", 5126},
         {"count", 4},
         {"type", "VEC3"},
         {"min", {0, 0, 0}},
         {"max", {1, 1, 0}}},
        {{"bufferView", 1}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}},
      {"bufferViews",
       {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
        {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 12}}}},
      {"buffers", {{{"byteLength", 60}, {"uri", "tri.bin"}}}}};
  if (!external_buffer) j["buffers"][0].erase("uri");
  return j;
}

TEST(MpbrGltf, NodesPrimitivesAndMaterials) {
  const fs::path d = out_dir("gltf");
  write_gltf(d);
  const Mesh m = load_gltf(d / "scene.gltf");
  ASSERT_EQ(m.positions.size(), 8u);
  ASSERT_EQ(m.triangle_count(), 4u);  // 2 indexed + 2 from the 4-vertex strip
  // Node 1: T(1,2,3) S(2): (1,1,0) -> (3,4,3).
  EXPECT_EQ(m.positions[2], glm::vec3(3, 4, 3));
  // Node 2: rotation 90 deg about z then +5 in x: (1,0,0) -> (5,1,0), (1,1,0) -> (4,1,0).
  EXPECT_NEAR(glm::length(m.positions[5] - glm::vec3(5, 1, 0)), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::length(m.positions[6] - glm::vec3(4, 1, 0)), 0.0f, 1e-6f);
  using T = std::array<std::uint32_t, 3>;
  EXPECT_EQ(m.triangles[0], (T{0, 1, 2}));
  EXPECT_EQ(m.triangles[1], (T{0, 2, 3}));
  EXPECT_EQ(m.triangles[2], (T{4, 5, 6}));
  EXPECT_EQ(m.triangles[3], (T{6, 5, 7}));  // strip: odd triangles swap to keep the winding
  EXPECT_EQ(m.material_of, (std::vector<std::uint16_t>{1, 1, 2, 2}));
  ASSERT_EQ(m.materials.size(), 3u);
  const Material& g = m.materials[1];
  EXPECT_EQ(g.name, "glass");
  EXPECT_FLOAT_EQ(g.refractive_index, 1.33f);
  EXPECT_FLOAT_EQ(g.transmission, 0.9f);
  const float f0 = std::pow(0.33f / 2.33f, 2.0f);
  EXPECT_NEAR(g.specular.r, f0, 1e-6f);
  EXPECT_NEAR(g.diffuse.r, 0.9f * 0.1f, 1e-6f);
  EXPECT_NEAR(g.reflectivity, f0, 1e-6f);
  EXPECT_FLOAT_EQ(g.specular_exponent, 10000.0f);  // roughness 0: the clamp
  const Material& mt = m.materials[2];
  EXPECT_FLOAT_EQ(mt.refractive_index, 1.5f);  // glTF default ior
  EXPECT_EQ(mt.diffuse, glm::vec3(0.0f));
  EXPECT_NEAR(glm::length(mt.specular - glm::vec3(1.0f, 0.5f, 0.2f)), 0.0f, 1e-6f);
  EXPECT_NEAR(mt.specular_exponent, 30.0f, 1e-3f);  // alpha = 0.25: 2 / alpha^2 - 2
  EXPECT_NEAR(mt.reflectivity, 0.25f, 1e-6f);
  EXPECT_EQ(mt.transmission, 0.0f);
}

// The same scene as a binary .glb: header, JSON chunk, BIN chunk (glTF 2.0 spec, sec. 4.4).
TEST(MpbrGltf, BinaryGlb) {
  const fs::path d = out_dir("glb");
  write_gltf(d);
  std::string json = gltf_json(false).dump();
  while (json.size() % 4) json += ' ';
  std::string bin = gltf_bin(false);
  while (bin.size() % 4) bin += '\0';
  auto u32 = [](std::string& o, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) o += static_cast<char>((v >> (8 * i)) & 0xff);
  };
  std::string glb;
  u32(glb, 0x46546C67);  // "glTF"
  u32(glb, 2);
  u32(glb, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  u32(glb, static_cast<std::uint32_t>(json.size()));
  u32(glb, 0x4E4F534A);  // "JSON"
  glb += json;
  u32(glb, static_cast<std::uint32_t>(bin.size()));
  u32(glb, 0x004E4942);  // "BIN"
  glb += bin;
  write_text(d / "scene.glb", glb);
  const Mesh g = load_mesh(d / "scene.glb");
  const Mesh t = load_gltf(d / "scene.gltf");
  EXPECT_EQ(g.positions, t.positions);
  EXPECT_EQ(g.triangles, t.triangles);
  EXPECT_EQ(g.material_of, t.material_of);
}

TEST(MpbrGltf, Errors) {
  const fs::path d = out_dir("gltf_errors");
  write_gltf(d, "bad");
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "index 5 = 9 out of range"});
  write_text(d / "broken.gltf", "{ not json");
  expect_error<std::runtime_error>([&] { load_gltf(d / "broken.gltf"); }, {"broken.gltf"});
  expect_error<std::runtime_error>([&] { load_gltf(d / "none.gltf"); },
                                   {"none.gltf", "no such file"});
  nlohmann::json j = gltf_json(true);
  j["materials"][0]["extensions"]["KHR_materials_ior"]["ior"] = "high";
  write_text(d / "ior.gltf", j.dump());
  expect_error<std::runtime_error>([&] { load_gltf(d / "ior.gltf"); },
                                   {"ior.gltf", "KHR_materials_ior.ior", "not a number"});
  j = gltf_json(true);
  j["accessors"][0]["count"] = 40;
  write_text(d / "count.gltf", j.dump());
  expect_error<std::runtime_error>([&] { load_gltf(d / "count.gltf"); }, {"count.gltf"});
  fs::remove(d / "tri.bin");
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); }, {"scene.gltf"});
}

TEST(MpbrMesh, LoadMeshAndFindAsset) {
  const fs::path d = out_dir("dispatch");
  fs::create_directories(d / "a");
  fs::create_directories(d / "b");
  write_gltf(d / "b");
  write_text(d / "b" / "t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  write_text(d / "b" / "t.ply", "ply\n");
  EXPECT_EQ(load_mesh(d / "b" / "t.obj").triangle_count(), 1u);
  EXPECT_EQ(load_mesh(d / "b" / "scene.gltf").triangle_count(), 4u);
  expect_error<std::runtime_error>([&] { load_mesh(d / "b" / "t.ply"); },
                                   {"t.ply", ".ply", ".obj"});
  EXPECT_EQ(find_asset("t.obj", {d / "a", d / "b"}), d / "b" / "t.obj");
  EXPECT_EQ(find_asset((d / "b" / "t.obj").string(), {}), d / "b" / "t.obj");
  expect_error<std::runtime_error>(
      [&] {
        find_asset("x.obj", {d / "a", d / "b"});
      },
      {"x.obj", (d / "a" / "x.obj").string(), (d / "b" / "x.obj").string()});
  expect_error<std::runtime_error>([&] { find_asset("x.obj", {}); }, {"--assets"});
}

// ---- Table II meshes ----------------------------------------------------------------------

// A README table row "| name.obj | 12,345 | ..." -> (name.obj, 12345); false for other lines.
// (Parsed by hand: std::regex trips GCC 12's -Wmaybe-uninitialized in the sanitizer build.)
bool table_row(const std::string& line, std::string& file, std::size_t& count) {
  auto cells = std::vector<std::string>{};
  if (line.empty() || line[0] != '|') return false;
  std::size_t at = 1;
  while (at < line.size()) {
    const std::size_t bar = line.find('|', at);
    if (bar == std::string::npos) break;
    std::string c = line.substr(at, bar - at);
    c.erase(0, c.find_first_not_of(' '));
    c.erase(c.find_last_not_of(' ') + 1);
    cells.push_back(c);
    at = bar + 1;
  }
  if (cells.size() < 2 || cells[0].size() < 5 || cells[0].substr(cells[0].size() - 4) != ".obj") return false;
  std::string n;
  for (char ch : cells[1]) {
    if (ch == ',') continue;
    if (ch < '0' || ch > '9') return false;
    n += ch;
  }
  if (n.empty()) return false;
  file = cells[0];
  count = std::stoul(n);
  return true;
}

fs::path models_dir() {
  return fs::path(RTLM_SOURCE_DIR) / ".." / "shared" / "data" / "models";
}

TEST(MpbrTableII, MeshesLoadWithTheReadmeCounts) {
  const fs::path dir = models_dir();
  if (!fs::exists(dir / "README.md")) GTEST_SKIP() << "no " << dir;
  std::ifstream in(dir / "README.md");
  std::string line;
  int checked = 0;
  nlohmann::json pub =
      nlohmann::json::parse(std::ifstream(fs::path(RTLM_SOURCE_DIR) / ".." / "shared" / "targets" /
                                          "published.json"))["mpbr"]["table_ii_fps"];
  while (std::getline(in, line)) {
    std::string file;
    std::size_t want = 0;
    if (!table_row(line, file, want)) continue;
    const Mesh m = load_obj(dir / file);
    EXPECT_EQ(m.triangle_count(), want) << file;
    EXPECT_FALSE(m.bounds().empty);
    for (const auto& t : m.triangles)
      for (auto i : t) ASSERT_LT(i, m.positions.size());
    // Where published.json gives the paper's count, it agrees too.
    std::string key = file.substr(0, file.size() - 4);
    std::replace(key.begin(), key.end(), '-', '_');
    if (pub.contains(key) && pub[key]["triangles"].is_number()) {
      EXPECT_EQ(pub[key]["triangles"].get<std::size_t>(), want) << key;
    }
    ++checked;
  }
  EXPECT_EQ(checked, 11);
}

// ---- placement ----------------------------------------------------------------------------

void expect_placed(const Placement& pl, const Plane& floor, const CameraIntrinsics& cam, int w,
                   int h, double share) {
  double lowest = 1e30;
  for (const auto& t : pl.mesh.triangles)
    for (auto i : t) {
      const glm::dvec3 p(pl.mesh.positions[i]);
      ASSERT_LT(p.z, 0.0);
      const glm::dvec2 px = project(p, cam, w, h);
      ASSERT_GE(px.x, 0.0);
      ASSERT_LE(px.x, w);
      ASSERT_GE(px.y, 0.0);
      ASSERT_LE(px.y, h);
      lowest = std::min(lowest, std::abs(floor.offset) > 0
                                    ? floor.distance(p) * (floor.offset < 0 ? 1 : -1)
                                    : 0.0);
    }
  // Rests on the floor: the lowest vertex touches it (1 mm), nothing below.
  EXPECT_NEAR(lowest, 0.0, 1e-3);
  EXPECT_NEAR(pl.share, share, 0.01);
  // Front (+z of the object) faces the camera.
  const glm::dvec3 front = glm::normalize(glm::dvec3(pl.transform[2]));
  EXPECT_GT(glm::dot(front, glm::normalize(-pl.anchor)), 0.5);
}

TEST(MpbrPlacement, OnTheSyntheticFloorInsideTheView) {
  SyntheticParams sp;
  sp.area_light_samples = 1;
  const SyntheticScene s = synthetic_indoor(sp);
  Mesh box;
  box.positions = {{-1, 0, -2}, {3, 0, -2}, {3, 5, -2}, {-1, 5, 4}};
  box.triangles = {{0, 1, 2}, {0, 2, 3}};
  box.material_of = {0, 0};
  for (double share : {0.2, 0.4, 0.6}) {
    PlacementParams pp;
    pp.view_share = share;
    const Placement pl = place_object(box, s.floor, s.maps.camera, 640, 480, pp);
    expect_placed(pl, s.floor, s.maps.camera, 640, 480, share);
  }
  PlacementParams bad;
  bad.view_share = 0;
  expect_error<std::invalid_argument>(
      [&] { place_object(box, s.floor, s.maps.camera, 640, 480, bad); }, {"view_share"});
  bad = {};
  bad.anchor_row = 0.1;  // above the horizon: the ray misses the floor
  expect_error<std::runtime_error>(
      [&] { place_object(box, s.floor, s.maps.camera, 640, 480, bad); },
      {"does not meet the floor"});
  expect_error<std::invalid_argument>(
      [&] { place_object(Mesh{}, s.floor, s.maps.camera, 640, 480); }, {"no triangles"});
}

TEST(MpbrPlacement, TableIIBunnyOnTheFloorFoundInTheMaps) {
  const fs::path f = models_dir() / "stanford-bunny.obj";
  if (!fs::exists(f)) GTEST_SKIP() << "no " << f;
  SyntheticParams sp;
  sp.area_light_samples = 1;
  const SyntheticScene s = synthetic_indoor(sp);
  const Plane floor = floor_from_maps(s.maps);
  const Mesh bunny = load_obj(f);
  const Placement pl = place_object(bunny, floor, s.maps.camera, 640, 480);
  expect_placed(pl, floor, s.maps.camera, 640, 480, PlacementParams{}.view_share);
  std::printf(
      "bunny: scale %.4f, anchor (%.3f %.3f %.3f), screen (%.1f %.1f)-(%.1f %.1f), "
      "share %.4f\n",
      pl.scale, pl.anchor.x, pl.anchor.y, pl.anchor.z, pl.screen_lo.x, pl.screen_lo.y,
      pl.screen_hi.x, pl.screen_hi.y, pl.share);
  EXPECT_EQ(pl.mesh.triangle_count(), bunny.triangle_count());
}

TEST(MpbrPlacement, ByPixelsTheSilhouetteCoversTheShare) {
  SyntheticParams sp;
  sp.area_light_samples = 1;
  const SyntheticScene s = synthetic_indoor(sp);
  // covered_pixels on a known square: 10 x 10 pixel centres inside a square facing the camera.
  Mesh sq;
  const double f = s.maps.camera.focal_px(480);
  const double z = -2.0, h = 5.0 * 2.0 / f;  // 5 px from the centre each way at depth 2
  sq.positions = {{-h, -h, z}, {h, -h, z}, {h, h, z}, {-h, h, z}};
  sq.triangles = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(covered_pixels(sq, glm::dmat4(1.0), s.maps.camera, 640, 480), 100u);
  // Two shapes of the same box share cover the same pixels under share_of = pixels.
  Mesh thin = sq, wide = sq;
  thin.positions = {{0, 0, 0}, {0.3f, 0, 0}, {0.3f, 3, 0}, {0, 3, 0}};
  wide.positions = {{-1, 0, 0}, {1, 0, 0}, {1, 2, 0}, {-1, 2, 0}};
  for (const Mesh* m : {&thin, &wide}) {
    PlacementParams pp;
    pp.share_of = PlacementParams::ShareOf::Pixels;
    pp.view_share = 0.03;
    const Placement pl = place_object(*m, s.floor, s.maps.camera, 640, 480, pp);
    EXPECT_NEAR(pl.pixel_share, 0.03, 0.0015);
    EXPECT_EQ(covered_pixels(pl.mesh, glm::dmat4(1.0), s.maps.camera, 640, 480),
              static_cast<std::size_t>(std::lround(pl.pixel_share * 640 * 480)));
  }
}

}  // namespace
