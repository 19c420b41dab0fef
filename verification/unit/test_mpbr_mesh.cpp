// Unit tests of the Mobile-PBR objects: the OBJ parser (every face-vertex form, negative
// indices, fan triangulation, .mtl materials, every error path naming file and line), the glTF
// loader on a .gltf + .bin written here by hand (node transforms, indexed and strip
// primitives, metallic-roughness, KHR_materials_ior / KHR_materials_transmission, errors),
// load_mesh / find_asset, the Table II meshes of scenes/data/models (triangle counts against
// the README's table and published.json), and the canonical placement (inside the view, on the
// floor, facing the camera, the requested share).
#include "scenes/mpbr/mesh.hpp"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <functional>
#include <future>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <glm/geometric.hpp>

#include "scenes/mpbr/background.hpp"
#include "scenes/mpbr/placement.hpp"
#include "tlm/config.hpp"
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
  expect_error<std::runtime_error>([&] { load_obj(d / "none.obj"); }, {"none.obj", "no such file"});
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
  return fs::path(RTLM_SOURCE_DIR) / "scenes" / "data" / "models";
}

TEST(MpbrTableII, MeshesLoadWithTheReadmeCounts) {
  const fs::path dir = models_dir();
  if (!fs::exists(dir / "README.md")) GTEST_SKIP() << "no " << dir;
  std::ifstream in(dir / "README.md");
  std::string line;
  int checked = 0;
  // The repository's copy of the published Table II rows (verification/calibration/targets.json,
  // taken from the paper): mesh -> triangle count.
  std::map<std::string, std::size_t> pub;
  const nlohmann::json targets =
      nlohmann::json::parse(std::ifstream(fs::path(RTLM_SOURCE_DIR) / "verification" / "calibration" / "targets.json"));
  for (const auto& t : targets.at("targets"))
    if (t.contains("mesh") && t.contains("triangles")) pub[t["mesh"].get<std::string>()] = t["triangles"].get<std::size_t>();
  ASSERT_EQ(pub.size(), 6u);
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
    const std::string key = file.substr(0, file.size() - 4);
    if (pub.count(key)) {
      EXPECT_EQ(pub[key], want) << key;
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

// ---- hostile inputs ------------------------------------------------------------------------
// Every class of broken or malicious file a user can hand the loaders: each must come back at
// once as an exception naming the file (and line or glTF object) and the fault.

// Runs `load` (returns a description of the outcome) in the background; it must finish within
// 5 s. If it blocks (an open() of the FIFO waiting for a writer), a writer is opened to release
// it, so the test fails instead of hanging.
template <class F>
std::string within_5s(const fs::path& fifo, F load) {
  auto fut = std::async(std::launch::async, [load]() -> std::string {
    try {
      return load();
    } catch (const std::exception& e) {
      return std::string("error: ") + e.what();
    }
  });
  if (fut.wait_for(std::chrono::seconds(5)) != std::future_status::ready) {
    ADD_FAILURE() << "the load blocked on the FIFO " << fifo;
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    if (fd >= 0) ::close(fd);
  }
  return fut.get();
}

void make_fifo(const fs::path& p) { ASSERT_EQ(::mkfifo(p.c_str(), 0600), 0) << p; }

bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// The one warning of `m` containing `part` ("" when none).
std::string warning_with(const Mesh& m, const std::string& part) {
  for (const auto& w : m.warnings)
    if (has(w, part)) return w;
  return {};
}

const char* kTri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

TEST(MpbrObjHostile, FifoAndDirectoryRefusedBeforeOpening) {
  const fs::path d = out_dir("obj_fifo");
  make_fifo(d / "pipe.obj");
  const std::string r = within_5s(d / "pipe.obj", [&] {
    load_obj(d / "pipe.obj");
    return std::string("loaded");
  });
  EXPECT_TRUE(has(r, "error: ")) << r;
  EXPECT_TRUE(has(r, "pipe.obj")) << r;
  EXPECT_TRUE(has(r, "FIFO")) << r;
  // Through load_mesh too, and as the platform's ConfigError (exit code 2).
  const std::string r2 = within_5s(d / "pipe.obj", [&] {
    try {
      load_mesh(d / "pipe.obj");
    } catch (const tlm::ConfigError& e) {
      return std::string("ConfigError: ") + e.what();
    }
    return std::string("loaded");
  });
  EXPECT_TRUE(has(r2, "ConfigError: ") && has(r2, "pipe.obj") && has(r2, "FIFO")) << r2;
  fs::create_directories(d / "folder.obj");
  expect_error<tlm::ConfigError>([&] { load_obj(d / "folder.obj"); },
                                 {"folder.obj", "a directory"});
  fs::create_symlink("/dev/null", d / "null.obj");
  expect_error<tlm::ConfigError>([&] { load_mesh(d / "null.obj"); },
                                 {"null.obj", "a character device"});
}

TEST(MpbrObjHostile, NoTrianglesIsAnErrorNamingTheFile) {
  const fs::path d = out_dir("obj_empty");
  write_text(d / "empty.obj", "");
  expect_error<std::runtime_error>(
      [&] { load_obj(d / "empty.obj"); },
      {"empty.obj", "no triangles", "0 vertex lines", "0 face lines", "0 lines not understood"});
  write_text(d / "comments.obj", "# only\n\n   \n# comments\n");
  expect_error<std::runtime_error>([&] { load_obj(d / "comments.obj"); },
                                   {"comments.obj", "no triangles"});
  write_text(d / "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\np 1 2 3\nl 1 2\n");
  expect_error<std::runtime_error>([&] { load_obj(d / "points.obj"); },
                                   {"points.obj", "no triangles", "3 vertex lines",
                                    "0 face lines"});
  // A binary file (bytes outside ASCII, NULs, a few newlines): never a keyword.
  std::string bin;
  std::uint32_t x = 12345;
  for (int i = 0; i < 4096; ++i) {
    x = x * 1664525u + 1013904223u;
    const auto b = static_cast<unsigned char>(x >> 24);
    bin += i % 97 == 0 ? '\n' : static_cast<char>(b < 0x80 ? (b == 0 ? 0 : b | 0x80) : b);
  }
  write_text(d / "binary.obj", bin);
  expect_error<std::runtime_error>([&] { load_obj(d / "binary.obj"); },
                                   {"binary.obj", "no triangles", "0 vertex lines",
                                    "lines not understood", "the first at line 2"});
  try {
    load_obj(d / "binary.obj");
  } catch (const std::exception& e) {
    EXPECT_LT(std::strlen(e.what()), 400u) << "a binary file's bytes are not echoed whole";
  }
}

TEST(MpbrObjHostile, FaceIndicesOutOfRangeNameTheLine) {
  const fs::path d = out_dir("obj_index");
  const std::string v3 = "v 0 0 0\nv 1 0 0\nv 1 1 0\n";
  struct Case {
    std::string text, line, what;
  };
  const std::vector<Case> cases{
      {v3 + "f 1 2 0\n", ":4", "index 0"},
      {v3 + "f 1 2 4\n", ":4", "index 4 out of range (1..3"},
      {v3 + "f 1 2 -4\n", ":4", "index -4 out of range"},
      {v3 + "f 1 2 -9223372036854775808\n", ":4", "out of range"},
      {v3 + "f 1 2 99999999999999999999999999\n", ":4", "out of range"},
      {"f 1 2 3\n" + v3, ":1", "no vertex defined before this line"},
      {v3 + "vt 0 0\nf 1/1 2/2 3/1\n", ":5", "texture coordinate index 2 out of range"},
      {v3 + "vn 0 0 1\nf 1//1 2//-2 3//1\n", ":5", "normal index -2 out of range"},
      {v3 + "f 1 2 3/\n", ":4", "empty texture coordinate index"},
      {v3 + "vt 0 0\nf 1/1/ 2/1 3/1\n", ":5", "empty normal index"},
      {v3 + "f 1 2 3/x\n", ":4", "'x' is not an integer"},
      {v3 + "f 1 2 /3\n", ":4", "no position index"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path f = d / ("i" + std::to_string(i) + ".obj");
    write_text(f, cases[i].text);
    expect_error<std::runtime_error>([&] { load_obj(f); },
                                     {f.filename().string() + cases[i].line, cases[i].what});
  }
}

TEST(MpbrObjHostile, NonFiniteCoordinatesNameTheLine) {
  const fs::path d = out_dir("obj_nan");
  const std::vector<std::pair<std::string, std::string>> cases{
      {"v nan 0 0\n", ":1"},
      {"v 0 1 0\nv 0 inf 0\n", ":2"},
      {"v 0 0 -infinity\n", ":1"},
      {"v 0 0 1e39\n", ":1"},            // beyond float
      {"v 0 0 0\nv 0 0 0 NaN\n", ":2"},  // w
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path f = d / ("n" + std::to_string(i) + ".obj");
    write_text(f, cases[i].first + kTri);
    expect_error<std::runtime_error>([&] { load_obj(f); },
                                     {f.filename().string() + cases[i].second, "not a finite"});
  }
  write_text(d / "w.obj", "v 3e38 0 0 1e-10\n");  // finite, but not after dividing by w
  expect_error<std::runtime_error>([&] { load_obj(d / "w.obj"); },
                                   {"w.obj:1", "w = ", "not finite"});
  // Finite but so far apart that the extent overflows.
  write_text(d / "far.obj", "v -3e38 0 0\nv 3e38 0 0\nv 0 1 0\nf 1 2 3\n");
  expect_error<std::runtime_error>([&] { load_obj(d / "far.obj"); },
                                   {"far.obj", "extent", "not finite"});
  // Underflow is zero, not an error.
  write_text(d / "tiny.obj", "v 1e-400 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_EQ(load_obj(d / "tiny.obj").positions[0], glm::vec3(0.0f));
}

TEST(MpbrObjHostile, LinesNotUnderstoodGiveOneWarning) {
  const fs::path d = out_dir("obj_unknown");
  write_text(d / "a.obj",
             "o thing\nv 0 0 0\nfoo 1 2\nv 1 0 0\ng grp\ns off\nv 0 1 0\nbar\nf 1 2 3\nbaz\n");
  const Mesh m = load_obj(d / "a.obj");
  EXPECT_EQ(m.triangle_count(), 1u);
  ASSERT_EQ(m.warnings.size(), 1u);
  EXPECT_TRUE(has(m.warnings[0], "a.obj")) << m.warnings[0];
  EXPECT_TRUE(has(m.warnings[0], "3 lines not understood")) << m.warnings[0];
  EXPECT_TRUE(has(m.warnings[0], "line 3")) << m.warnings[0];
  EXPECT_TRUE(has(m.warnings[0], "'foo'")) << m.warnings[0];
  EXPECT_TRUE(has(m.warnings[0], "ignored")) << m.warnings[0];
}

TEST(MpbrObjHostile, DegenerateTrianglesCountedIntoOneWarning) {
  const fs::path d = out_dir("obj_degenerate");
  write_text(d / "a.obj",
             "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\n"
             "f 1 2 3\n"
             "f 1 1 2\n"   // repeated vertex
             "f 1 2 4\n"   // collinear
             "f 3 2 1\n");
  const Mesh m = load_obj(d / "a.obj");
  EXPECT_EQ(m.triangle_count(), 4u);  // kept
  ASSERT_EQ(m.warnings.size(), 1u);
  EXPECT_TRUE(has(m.warnings[0], "a.obj")) << m.warnings[0];
  EXPECT_TRUE(has(m.warnings[0], "2 degenerate")) << m.warnings[0];
  EXPECT_TRUE(has(m.warnings[0], "line 6")) << m.warnings[0];
  EXPECT_TRUE(has(m.warnings[0], "kept")) << m.warnings[0];
  write_text(d / "all.obj", "v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\nf 1 1 1\n");
  expect_error<std::runtime_error>([&] { load_obj(d / "all.obj"); },
                                   {"all.obj", "all 2 triangles are degenerate"});
}

TEST(MpbrObjHostile, LongTokensAreClippedInMessages) {
  const fs::path d = out_dir("obj_long");
  const std::string huge(200000, 'x');
  auto expect_short = [&](const std::string& file, const std::string& text,
                          std::initializer_list<std::string> parts) {
    write_text(d / file, text);
    try {
      load_obj(d / file);
      ADD_FAILURE() << file << ": no exception";
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      EXPECT_LT(msg.size(), 400u) << file;
      EXPECT_TRUE(has(msg, "...")) << msg.substr(0, 400);
      for (const auto& p : parts) EXPECT_TRUE(has(msg, p)) << msg.substr(0, 400) << " / " << p;
    }
  };
  expect_short("v.obj", "v 0 0 " + huge + "\n", {"v.obj:1", "not a finite number"});
  expect_short("f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 " + std::string(5000, '7') + "\n",
               {"f.obj:4", "out of range"});
  expect_short("i.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/" + huge + "\n", {"i.obj:4"});
  expect_short("e.obj", huge + "\n", {"e.obj", "no triangles", "1 lines not understood"});
  // Warnings are clipped too: a long unknown keyword, a long usemtl name, a long mtllib name.
  write_text(d / "w.obj", huge + "\nusemtl " + huge + "\nmtllib " + huge + "\n" + kTri);
  const Mesh m = load_obj(d / "w.obj");
  ASSERT_EQ(m.warnings.size(), 3u);
  for (const auto& w : m.warnings) {
    EXPECT_LT(w.size(), 400u) << w.substr(0, 400);
    EXPECT_TRUE(has(w, "...")) << w.substr(0, 400);
  }
}

TEST(MpbrObjHostile, MtllibThatCannotBeReadIsAWarning) {
  const fs::path root = out_dir("obj_mtllib");
  const fs::path d = root / "asset";
  fs::create_directories(d / "sub.mtl");
  make_fifo(d / "pipe.mtl");
  write_text(root / "outside.mtl", "newmtl evil\nKd 1 0 0\n");
  write_text(d / "ok.mtl", "newmtl good\nKd 0 1 0\n");
  fs::create_symlink(root / "outside.mtl", d / "link.mtl");
  write_text(d / "a.obj",
             "mtllib missing.mtl\n"                           // 1
             "mtllib sub.mtl\n"                               // 2
             "mtllib pipe.mtl\n"                              // 3
             "mtllib ../outside.mtl\n"                        // 4
             "mtllib " + (root / "outside.mtl").string() + "\n"  // 5
             "mtllib link.mtl\n"                              // 6
             "mtllib ok.mtl ok.mtl\n" +                        // 7: read once
             std::string(kTri) + "usemtl good\nf 1 2 3\n");
  const std::string r = within_5s(d / "pipe.mtl", [&] {
    const Mesh m = load_obj(d / "a.obj");
    std::string s = "materials " + std::to_string(m.materials.size());
    for (const auto& w : m.warnings) s += "\n" + w;
    return s;
  });
  EXPECT_TRUE(has(r, "materials 2")) << r;  // default + good; evil never read
  EXPECT_TRUE(has(r, "a.obj:1: mtllib 'missing.mtl'")) << r;
  EXPECT_TRUE(has(r, "no such file")) << r;
  EXPECT_TRUE(has(r, "a.obj:2: mtllib 'sub.mtl'")) << r;
  EXPECT_TRUE(has(r, "a directory")) << r;
  EXPECT_TRUE(has(r, "a.obj:3: mtllib 'pipe.mtl'")) << r;
  EXPECT_TRUE(has(r, "FIFO")) << r;
  EXPECT_TRUE(has(r, "a.obj:4: mtllib '../outside.mtl'")) << r;
  EXPECT_TRUE(has(r, "outside the OBJ's folder")) << r;
  EXPECT_TRUE(has(r, "a.obj:5")) << r;
  EXPECT_TRUE(has(r, "an absolute path")) << r;
  EXPECT_TRUE(has(r, "a.obj:6: mtllib 'link.mtl'")) << r;
  EXPECT_FALSE(has(r, "a.obj:7")) << r;
  ObjOptions strict;
  strict.strict_materials = true;
  write_text(d / "b.obj", "mtllib sub.mtl\n" + std::string(kTri));
  expect_error<std::runtime_error>([&] { load_obj(d / "b.obj", strict); },
                                   {"b.obj:1", "sub.mtl", "a directory"});
}

TEST(MpbrObjHostile, LineEndingsBomAndVertexForms) {
  const fs::path d = out_dir("obj_forms");
  write_text(d / "cr.obj", "v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r");  // classic Mac line ends
  EXPECT_EQ(load_obj(d / "cr.obj").triangle_count(), 1u);
  write_text(d / "bom.obj", "\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  const Mesh b = load_obj(d / "bom.obj");
  EXPECT_EQ(b.triangle_count(), 1u);
  EXPECT_TRUE(b.warnings.empty());
  write_text(d / "rgb.obj", "v 0 0 0 1 0 0\nv 2 0 0 0 1 0\nv 0 2 0 0 0 1\nf 1 2 3\n");
  EXPECT_EQ(load_obj(d / "rgb.obj").positions[1], glm::vec3(2, 0, 0));  // colour, not w
  write_text(d / "five.obj", "v 0 0 0 1 1\n" + std::string(kTri));
  expect_error<std::runtime_error>([&] { load_obj(d / "five.obj"); }, {"five.obj:1", "5 values"});
  write_text(d / "crlf_lines.obj", "v 0 0 0\r\nv 1 0 0\r\n\r\nv 0 1 0\r\nf 1 2 x\r\n");
  expect_error<std::runtime_error>([&] { load_obj(d / "crlf_lines.obj"); }, {"crlf_lines.obj:5"});
}

// ---- glTF hostile ---------------------------------------------------------------------------

void write_scene(const fs::path& dir, const nlohmann::json& j,
                 const std::string& bin = gltf_bin(false),
                 const std::string& name = "scene.gltf") {
  write_text(dir / "tri.bin", bin);
  write_text(dir / name, j.dump());
}

std::string make_glb(const std::string& json_in, const std::string& bin_in) {
  std::string json = json_in, bin = bin_in;
  while (json.size() % 4) json += ' ';
  while (bin.size() % 4) bin += '\0';
  auto u32 = [](std::string& o, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) o += static_cast<char>((v >> (8 * i)) & 0xff);
  };
  std::string glb;
  u32(glb, 0x46546C67);
  u32(glb, 2);
  u32(glb, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  u32(glb, static_cast<std::uint32_t>(json.size()));
  u32(glb, 0x4E4F534A);
  glb += json;
  u32(glb, static_cast<std::uint32_t>(bin.size()));
  u32(glb, 0x004E4942);
  glb += bin;
  return glb;
}

TEST(MpbrGltfHostile, FifoDirectoryAndOversizeRefusedBeforeReading) {
  const fs::path d = out_dir("gltf_fifo");
  make_fifo(d / "pipe.gltf");
  std::string r = within_5s(d / "pipe.gltf", [&] {
    load_gltf(d / "pipe.gltf");
    return std::string("loaded");
  });
  EXPECT_TRUE(has(r, "error: ") && has(r, "pipe.gltf") && has(r, "FIFO")) << r;
  make_fifo(d / "pipe.glb");
  r = within_5s(d / "pipe.glb", [&] {
    load_mesh(d / "pipe.glb");
    return std::string("loaded");
  });
  EXPECT_TRUE(has(r, "error: ") && has(r, "pipe.glb") && has(r, "FIFO")) << r;
  fs::create_directories(d / "folder.gltf");
  expect_error<tlm::ConfigError>([&] { load_gltf(d / "folder.gltf"); },
                                 {"folder.gltf", "a directory"});
  // 1 GiB + 1 byte (sparse: nothing is written): refused from its size, before it is read.
  { std::ofstream(d / "big.gltf") << "{"; }
  fs::resize_file(d / "big.gltf", (std::uintmax_t{1} << 30) + 1);
  expect_error<std::runtime_error>([&] { load_gltf(d / "big.gltf"); },
                                   {"big.gltf", "1073741825 bytes", "above the limit"});
  fs::remove(d / "big.gltf");
  // A FIFO as the external buffer.
  nlohmann::json j = gltf_json(true);
  j["buffers"][0]["uri"] = "buf.pipe";
  write_scene(d, j);
  make_fifo(d / "buf.pipe");
  r = within_5s(d / "buf.pipe", [&] {
    load_gltf(d / "scene.gltf");
    return std::string("loaded");
  });
  EXPECT_TRUE(has(r, "error: ") && has(r, "scene.gltf") && has(r, "buffer 0 uri 'buf.pipe'") &&
              has(r, "FIFO"))
      << r;
}

TEST(MpbrGltfHostile, BufferViewPastItsBuffer) {
  const fs::path d = out_dir("gltf_view");
  nlohmann::json j = gltf_json(true);
  j["bufferViews"][1]["byteLength"] = 100;  // 48 + 100 > 60
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "bufferView 1", "48..148", "buffer 0",
                                    "60 bytes"});
  j = gltf_json(true);
  j["bufferViews"][0]["byteOffset"] = 18446744073709551000ull;  // would wrap an offset + length
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "bufferView 0", "byteOffset", "out of range"});
  j = gltf_json(true);
  j["bufferViews"][0]["byteLength"] = 0;
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "bufferView 0", "byteLength is 0"});
  // The same fault in a .glb, whose buffer is the BIN chunk.
  j = gltf_json(false);
  j["bufferViews"][1]["byteOffset"] = 56;
  write_text(d / "s.glb", make_glb(j.dump(), gltf_bin(false)));
  expect_error<std::runtime_error>([&] { load_gltf(d / "s.glb"); },
                                   {"s.glb", "bufferView 1", "56..68", "60 bytes"});
}

TEST(MpbrGltfHostile, NegativeFractionalAndAbsurdJsonValuesRefused) {
  const fs::path d = out_dir("gltf_values");
  struct Case {
    std::function<void(nlohmann::json&)> edit;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases{
      {[](auto& j) { j["accessors"][0]["byteOffset"] = -4; },
       {"accessor 0", "byteOffset = -4", "negative"}},
      {[](auto& j) { j["accessors"][1]["count"] = 1.5; },
       {"accessor 1", "count", "not an integer"}},
      {[](auto& j) { j["accessors"][1]["count"] = 1e20; },
       {"accessor 1", "count", "not an integer"}},
      {[](auto& j) { j["accessors"][0]["bufferView"] = 4294967296ll; },  // int: would wrap to 0
       {"accessor 0", "bufferView = 4294967296", "out of range"}},
      {[](auto& j) { j["nodes"][1]["mesh"] = 4294967297ll; }, {"node 1", "mesh", "out of range"}},
      {[](auto& j) { j["nodes"][0]["children"] = {-1}; }, {"node 0", "children[0]", "negative"}},
      {[](auto& j) { j["scenes"][0]["nodes"] = {0, "two"}; },
       {"scene 0", "nodes[1]", "not a number"}},
      {[](auto& j) { j["scene"] = -1; }, {"scene = -1", "negative"}},
      {[](auto& j) { j["meshes"][0]["primitives"][0]["indices"] = -1; },
       {"mesh 0 primitive 0", "indices = -1", "negative"}},
      {[](auto& j) { j["meshes"][0]["primitives"][0]["mode"] = 7; },
       {"mesh 0 primitive 0", "mode = 7", "out of range"}},
      {[](auto& j) { j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = -2; },
       {"mesh 0 primitive 0 attribute", "POSITION = -2"}},
      {[](auto& j) { j["buffers"][0]["byteLength"] = -60; },
       {"buffer 0", "byteLength", "negative"}},
      {[](auto& j) { j["bufferViews"][0]["byteStride"] = 1000; },
       {"bufferView 0", "byteStride = 1000", "out of range"}},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    nlohmann::json j = gltf_json(true);
    cases[i].edit(j);
    const std::string name = "v" + std::to_string(i) + ".gltf";
    write_scene(d, j, gltf_bin(false), name);
    try {
      load_gltf(d / name);
      ADD_FAILURE() << name << ": no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_TRUE(has(e.what(), name)) << e.what();
      for (const auto& p : cases[i].parts) EXPECT_TRUE(has(e.what(), p)) << e.what() << " / " << p;
    }
  }
}

TEST(MpbrGltfHostile, AccessorPastItsView) {
  const fs::path d = out_dir("gltf_accessor");
  // Within the 60-byte buffer but past the 48-byte view: 12 + 4 x 12 = 60.
  nlohmann::json j = gltf_json(true);
  j["accessors"][0]["byteOffset"] = 12;
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "accessor 0", "needs bytes 0..60",
                                    "bufferView 0", "48 bytes"});
  // A stride that runs the last element out of the view: 16 x 3 + 12 = 60.
  j = gltf_json(true);
  j["bufferViews"][0]["byteStride"] = 16;
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "accessor 0", "stride 16", "48 bytes"});
  // A stride below the element size (elements would overlap).
  j = gltf_json(true);
  j["bufferViews"][0]["byteStride"] = 8;
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "accessor 0", "byteStride 8", "12-byte"});
  // An accessor no primitive uses is checked too.
  j = gltf_json(true);
  j["accessors"].push_back({{"bufferView", 1}, {"componentType", 5126}, {"count", 2},
                            {"type", "VEC3"}});
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "accessor 2", "bufferView 1", "12 bytes"});
  // Huge count: no overflow, no allocation.
  j = gltf_json(true);
  j["accessors"][1]["count"] = std::uint64_t{1} << 52;
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "accessor 1", "bufferView 1"});
}

TEST(MpbrGltfHostile, IndicesZeroCountsAndNonFinitePositions) {
  const fs::path d = out_dir("gltf_counts");
  nlohmann::json j = gltf_json(true);
  j["accessors"][0]["count"] = 0;  // POSITION of both meshes: nothing left
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "no triangles"});
  // An empty index accessor on one mesh: the other still loads.
  j = gltf_json(true);
  j["accessors"][1]["count"] = 0;
  write_scene(d, j);
  EXPECT_EQ(load_gltf(d / "scene.gltf").triangle_count(), 2u);
  // Indices past the vertices.
  write_scene(d, gltf_json(true), gltf_bin(true));
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "mesh 0 primitive 0", "= 9 out of range (0..3)"});
  // A NaN position in the buffer.
  std::string bin = gltf_bin(false);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(bin.data() + 16, &nan, 4);
  write_scene(d, gltf_json(true), bin);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "vertex 1", "not finite"});
}

TEST(MpbrGltfHostile, NoTrianglePrimitivesIsAnError) {
  const fs::path d = out_dir("gltf_points");
  nlohmann::json j = gltf_json(true);
  j["meshes"][0]["primitives"][0]["mode"] = 0;  // POINTS
  j["meshes"][1]["primitives"][0]["mode"] = 1;  // LINES
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "no triangles", "2 of them skipped"});
  j = gltf_json(true);
  j["scenes"][0]["nodes"] = nlohmann::json::array();
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "no triangles"});
  write_text(d / "empty.gltf", "");
  expect_error<std::runtime_error>([&] { load_gltf(d / "empty.gltf"); },
                                   {"empty.gltf", "not valid JSON"});
}

TEST(MpbrGltfHostile, UrisConfinedToTheFolder) {
  const fs::path root = out_dir("gltf_uri");
  const fs::path d = root / "a" / "b";
  fs::create_directories(d);
  write_text(root / "secret.bin", gltf_bin(false));
  fs::create_symlink(root / "secret.bin", d / "link.bin");
  fs::create_directories(d / "dir.bin");
  struct Case {
    std::string uri, why;
  };
  const std::vector<Case> buffers{
      {"../../../../etc/passwd", "outside the glTF's folder"},
      {"../../secret.bin", "outside the glTF's folder"},
      {"%2E%2E/%2E%2E/secret.bin", "outside the glTF's folder"},
      {"sub/../../../secret.bin", "outside the glTF's folder"},
      {"link.bin", "outside the glTF's folder"},
      {"/etc/passwd", "an absolute path"},
      {(root / "secret.bin").string(), "an absolute path"},
      {"file:///etc/passwd", "a URL"},
      {"dir.bin", "a directory"},
      {"nothere.bin", "no such file"},
      {"data:application/json;base64,AAAA", "data URI"},
      {"a%00b.bin", "control characters"},
  };
  for (const auto& c : buffers) {
    nlohmann::json j = gltf_json(true);
    j["buffers"][0]["uri"] = c.uri;
    write_scene(d, j);
    expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                     {"scene.gltf", "buffer 0 uri '" + c.uri.substr(0, 40), c.why});
  }
  // Inside the folder through '..': fine.
  fs::create_directories(d / "sub");
  nlohmann::json j = gltf_json(true);
  j["buffers"][0]["uri"] = "sub/../tri.bin";
  write_scene(d, j);
  EXPECT_EQ(load_gltf(d / "scene.gltf").triangle_count(), 4u);
  // Images are held to the same confinement ...
  for (const auto& c : std::vector<Case>{{"../../../../etc/passwd", "outside the glTF's folder"},
                                         {"/etc/passwd", "an absolute path"},
                                         {"dir.bin", "a directory"}}) {
    j = gltf_json(true);
    j["images"] = {{{"uri", c.uri}}};
    write_scene(d, j);
    expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                     {"scene.gltf", "image 0 uri '" + c.uri, c.why});
  }
  // ... but never read or decoded: a 3 GiB sparse "image" (over every read limit) and one that
  // is not an image at all load without a word; a missing one is a warning.
  { std::ofstream(d / "huge.png") << "x"; }
  fs::resize_file(d / "huge.png", std::uintmax_t{3} << 30);
  write_text(d / "junk.png", "not a png");
  j = gltf_json(true);
  j["images"] = {{{"uri", "huge.png"}}, {{"uri", "junk.png"}}};
  j["textures"] = {{{"source", 0}}, {{"source", 1}}};
  write_scene(d, j);
  Mesh m = load_gltf(d / "scene.gltf");
  EXPECT_EQ(m.triangle_count(), 4u);
  EXPECT_TRUE(m.warnings.empty()) << m.warnings[0];
  fs::remove(d / "huge.png");
  j["images"] = {{{"uri", "missing.png"}}};
  j["textures"] = {{{"source", 0}}};
  write_scene(d, j);
  m = load_gltf(d / "scene.gltf");
  EXPECT_EQ(m.triangle_count(), 4u);
  EXPECT_FALSE(warning_with(m, "missing.png").empty());
}

TEST(MpbrGltfHostile, GlbContainerChecked) {
  const fs::path d = out_dir("gltf_glb");
  const std::string good = make_glb(gltf_json(false).dump(), gltf_bin(false));
  write_text(d / "good.glb", good);
  EXPECT_EQ(load_gltf(d / "good.glb").triangle_count(), 4u);
  auto put32 = [](std::string& s, std::size_t at, std::uint32_t v) {
    for (std::size_t i = 0; i < 4; ++i) s[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
  };
  std::uint32_t json_len = 0;
  for (std::size_t i = 4; i-- > 0;)
    json_len = (json_len << 8) | static_cast<unsigned char>(good[12 + i]);
  const std::size_t bin_at = 20 + json_len;
  // The BIN chunk claims 8 bytes more than there are (tinygltf 2.7 would read past the file).
  std::string bad = good;
  put32(bad, bin_at, 68);
  write_text(d / "bin.glb", bad);
  expect_error<std::runtime_error>([&] { load_gltf(d / "bin.glb"); },
                                   {"bin.glb", "BIN chunk of 68 bytes", "runs past"});
  bad = good;
  put32(bad, 12, 0x7ffffff0);
  write_text(d / "json.glb", bad);
  expect_error<std::runtime_error>([&] { load_gltf(d / "json.glb"); },
                                   {"json.glb", "JSON chunk", "does not fit"});
  bad = good;
  put32(bad, 8, static_cast<std::uint32_t>(good.size() + 100));
  write_text(d / "len.glb", bad);
  expect_error<std::runtime_error>([&] { load_gltf(d / "len.glb"); },
                                   {"len.glb", "does not fit the file"});
  write_text(d / "short.glb", good.substr(0, 10));
  expect_error<std::runtime_error>([&] { load_gltf(d / "short.glb"); },
                                   {"short.glb", "too short"});
  write_text(d / "magic.glb", "GLTF" + good.substr(4));
  expect_error<std::runtime_error>([&] { load_gltf(d / "magic.glb"); }, {"magic.glb", "magic"});
}

TEST(MpbrGltfHostile, DeepJsonCyclesAndSharedChildren) {
  const fs::path d = out_dir("gltf_graph");
  // Extras nested 100000 deep (tinygltf converts extras recursively).
  std::string deep = gltf_json(true).dump();
  deep.pop_back();
  deep += ",\"extras\":" + std::string(100000, '[') + std::string(100000, ']') + "}";
  write_scene(d, nlohmann::json::object());
  write_text(d / "deep.gltf", deep);
  expect_error<std::runtime_error>([&] { load_gltf(d / "deep.gltf"); },
                                   {"deep.gltf", "nested deeper than 64"});
  // A cycle.
  nlohmann::json j = gltf_json(true);
  j["nodes"][1]["children"] = {0};
  write_scene(d, j);
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "node 0", "cycle"});
  // 41 nodes, each with the next one twice as children: 2^40 instances.
  j = gltf_json(true);
  j["nodes"] = nlohmann::json::array();
  for (int n = 0; n < 40; ++n) j["nodes"].push_back({{"children", {n + 1, n + 1}}});
  j["nodes"].push_back({{"mesh", 0}});
  j["scenes"][0]["nodes"] = {0};
  write_scene(d, j);
  const auto t0 = std::chrono::steady_clock::now();
  expect_error<std::runtime_error>([&] { load_gltf(d / "scene.gltf"); },
                                   {"scene.gltf", "more than 1000000 node instances"});
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(20));
}

}  // namespace
