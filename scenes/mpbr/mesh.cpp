// scenes/mpbr/mesh.hpp: OBJ (own parser) and glTF (tinygltf) loaders.
#include "scenes/mpbr/mesh.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat4x4.hpp>

#include "tlm/input_file.hpp"
#include "tlm/interrupt.hpp"

namespace rtlm::scenes::mpbr {

namespace fs = std::filesystem;

glm::vec4 Material::albedo() const {
  return {(1.0f - reflectivity) * (1.0f - transmission), 1.0f, reflectivity, transmission};
}

Bounds Mesh::bounds() const {
  Bounds b;
  for (const auto& t : triangles)
    for (std::uint32_t i : t) {
      const glm::vec3& p = positions[i];
      if (b.empty) {
        b.lo = b.hi = p;
        b.empty = false;
      } else {
        b.lo = glm::min(b.lo, p);
        b.hi = glm::max(b.hi, p);
      }
    }
  return b;
}

namespace {

// ---------------------------------------------------------------- limits and file access

// What a hostile file can make the loaders spend. Far above any real asset (the largest Table II
// mesh is 3.3 MB and 97k triangles), far below what would take the machine down.
constexpr std::uint64_t kMaxMeshFileBytes = std::uint64_t{1} << 30;       // .obj, .gltf, .glb
constexpr std::uint64_t kMaxMtlBytes = tlm::kMaxTextFileBytes;             // one .mtl
constexpr std::uint64_t kMaxExternalFileBytes = std::uint64_t{2} << 30;   // one glTF buffer file
constexpr std::uint64_t kMaxExternalTotalBytes = std::uint64_t{4} << 30;  // all of them
constexpr std::size_t kMaxVertices = 100'000'000;
constexpr std::size_t kMaxTriangles = 100'000'000;
constexpr std::size_t kMaxTokensPerLine = std::size_t{1} << 20;
constexpr std::size_t kMaxNameLength = 255;  // a file name (NAME_MAX on Linux)
constexpr std::size_t kClip = 40;            // echoed tokens are clipped to this many characters
constexpr std::size_t kMaxItemWarnings = 10; // per kind; the rest are counted

// A token or value for a message: at most `n` characters (then "..."), control characters
// replaced by '?' so a binary file cannot garble the terminal.
std::string clip(std::string_view s, std::size_t n = kClip) {
  std::string out;
  const std::size_t len = std::min(s.size(), n);
  out.reserve(len + 3);
  for (std::size_t i = 0; i < len; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    out += (c < 0x20 || c == 0x7f) ? '?' : s[i];
  }
  if (s.size() > n) out += "...";
  return out;
}

// A user-named file, whole: tlm::check_input_file first (missing, directory, FIFO, device:
// ConfigError naming `what` and the path, before anything is opened), then the size limit.
std::string slurp(const fs::path& path, const char* what, std::uint64_t limit) {
  const std::uint64_t size = tlm::check_input_file(path, what);
  if (size > limit)
    throw std::runtime_error(fmt::format("{} '{}': {} bytes, above the limit of {} bytes", what,
                                         path.string(), size, limit));
  std::string text, why;
  if (!tlm::read_regular_file(path, limit, text, why))
    throw std::runtime_error(fmt::format("{} '{}': cannot read: {}", what, path.string(), why));
  return text;
}

// A folder as a canonical path without a trailing separator (for `inside`).
fs::path canonical_dir(const fs::path& dir) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(dir.empty() ? fs::path(".") : dir, ec);
  if (ec) c = fs::absolute(dir.empty() ? fs::path(".") : dir).lexically_normal();
  if (!c.has_filename() && c.has_relative_path()) c = c.parent_path();
  return c;
}

// Whether `p` (symbolic links and '..' resolved) lies inside the folder `dir_canon`.
bool inside(const fs::path& dir_canon, const fs::path& p) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(p, ec);
  if (ec) return false;
  auto d = dir_canon.begin();
  auto e = c.begin();
  for (; d != dir_canon.end(); ++d, ++e)
    if (e == c.end() || *d != *e) return false;
  return true;
}

// ---------------------------------------------------------------- OBJ / MTL tokenising

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

// Splits a line into whitespace-separated tokens (views into the line); false when the line has
// more than kMaxTokensPerLine tokens.
bool tokenize(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    if (i >= line.size()) break;
    std::size_t j = i;
    while (j < line.size() && !is_space(line[j])) ++j;
    if (out.size() >= kMaxTokensPerLine) return false;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
  return true;
}

struct Where {
  const fs::path* file;
  std::size_t line;
  std::string str() const { return fmt::format("{}:{}", file->string(), line); }
};

[[noreturn]] void fail(const Where& w, const std::string& what) {
  throw std::runtime_error(fmt::format("{}: {}", w.str(), what));
}

float parse_float(std::string_view s, const Where& w, const char* what) {
  double v = 0.0;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (!s.empty() && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, v);
  if (ec == std::errc::result_out_of_range && p == e) {
    // Underflow (a denormal-small value such as 1e-400) is zero; overflow is not a number here.
    const std::size_t x = s.find_first_of("eE");
    if (x != std::string_view::npos && x + 1 < s.size() && s[x + 1] == '-') return 0.0f;
  } else if (ec == std::errc() && p == e && std::isfinite(v) &&
             std::abs(v) <= static_cast<double>(std::numeric_limits<float>::max())) {
    return static_cast<float>(v);
  }
  fail(w, fmt::format("{}: '{}' is not a finite number", what, clip(s)));
}

long parse_int(std::string_view s, const Where& w, const char* what) {
  long v = 0;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (!s.empty() && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, v);
  if (ec == std::errc::result_out_of_range && p == e)
    fail(w, fmt::format("{}: '{}' is out of range", what, clip(s)));
  if (ec != std::errc() || p != e)
    fail(w, fmt::format("{}: '{}' is not an integer", what, clip(s)));
  return v;
}

// Calls f(line number, tokens) for every line with a token after '#' comments are cut. Lines end
// at "\n", "\r\n" or a lone "\r"; a UTF-8 byte order mark at the start is skipped.
template <typename F>
void for_each_line(const std::string& text, const fs::path& path, F&& f) {
  std::size_t line = 0, at = 0;
  if (text.size() >= 3 && text.compare(0, 3, "\xEF\xBB\xBF") == 0) at = 3;
  std::vector<std::string_view> tok;
  while (at <= text.size()) {
    std::size_t nl = text.find_first_of("\r\n", at);
    if (nl == std::string::npos) nl = text.size();
    std::string_view l(text.data() + at, nl - at);
    ++line;
    if ((line & 0xffff) == 0)  // a Ctrl-C or SIGTERM stops a large file within a second
      tlm::checkpoint("reading " + path.filename().string(),
                      static_cast<double>(at) / static_cast<double>(text.size()));
    if (const auto hash = l.find('#'); hash != std::string_view::npos) l = l.substr(0, hash);
    if (!tokenize(l, tok))
      fail(Where{&path, line}, fmt::format("more than {} tokens on one line", kMaxTokensPerLine));
    if (!tok.empty()) f(line, tok);
    at = nl + ((nl + 1 < text.size() && text[nl] == '\r' && text[nl + 1] == '\n') ? 2 : 1);
  }
}

glm::vec3 parse_rgb(const std::vector<std::string_view>& tok, const Where& w) {
  if (tok.size() < 2) fail(w, fmt::format("'{}' needs a colour", tok[0]));
  if (tok[1] == "spectral" || tok[1] == "xyz")
    fail(w, fmt::format("'{} {}' colours are not supported (use r g b)", tok[0], tok[1]));
  const float r = parse_float(tok[1], w, "colour");
  // "Kd r" alone means grey r (MTL specification).
  const float g = tok.size() > 2 ? parse_float(tok[2], w, "colour") : r;
  const float b = tok.size() > 3 ? parse_float(tok[3], w, "colour") : r;
  return {r, g, b};
}

float unit_interval(float v, const Where& w, std::string_view key) {
  if (v < 0.0f || v > 1.0f) fail(w, fmt::format("'{}' = {} outside [0, 1]", key, v));
  return v;
}

// Minimal .mtl reader: appends the file's materials (by name) to `out`. `text` is the file.
void read_mtl(const fs::path& path, const std::string& text, std::vector<Material>& mats,
              std::map<std::string, std::uint16_t, std::less<>>& by_name) {
  Material* cur = nullptr;
  int illum = -1;
  auto finish = [&] {
    // Ray-traced reflection models (illum 3-7, MTL specification) reflect with Ks's strength.
    if (cur && illum >= 3 && illum <= 7)
      cur->reflectivity =
          std::clamp(std::max({cur->specular.r, cur->specular.g, cur->specular.b}), 0.0f, 1.0f);
  };
  for_each_line(text, path, [&](std::size_t line, const std::vector<std::string_view>& tok) {
    const Where w{&path, line};
    const std::string_view k = tok[0];
    if (k == "newmtl") {
      finish();
      if (tok.size() < 2) fail(w, "newmtl without a name");
      if (mats.size() >= 65536) fail(w, "more than 65536 materials");
      Material m;
      m.name = std::string(tok[1]);
      mats.push_back(m);
      cur = &mats.back();
      illum = -1;
      by_name[cur->name] = static_cast<std::uint16_t>(mats.size() - 1);
      return;
    }
    if (k != "Kd" && k != "Ks" && k != "Ns" && k != "Ni" && k != "d" && k != "Tr" && k != "illum")
      return;  // Ka, Ke, maps, ...: not used by the PE's shading
    if (!cur) fail(w, fmt::format("'{}' before any newmtl", k));
    if (k != "Kd" && k != "Ks" && tok.size() < 2) fail(w, fmt::format("'{}' needs a value", k));
    if (k == "Kd") {
      cur->diffuse = parse_rgb(tok, w);
    } else if (k == "Ks") {
      cur->specular = parse_rgb(tok, w);
    } else if (k == "Ns") {
      const float v = parse_float(tok[1], w, "Ns");
      if (v < 0.0f) fail(w, fmt::format("'Ns' = {} is negative", v));
      cur->specular_exponent = std::max(1.0f, v);
    } else if (k == "Ni") {
      const float v = parse_float(tok[1], w, "Ni");
      if (v <= 0.0f) fail(w, fmt::format("'Ni' = {} must be positive", v));
      cur->refractive_index = v;
    } else if (k == "d") {
      // "d -halo f" is the only option form; the factor is the last token.
      cur->opacity = unit_interval(parse_float(tok.back(), w, "d"), w, "d");
      cur->transmission = 1.0f - cur->opacity;
    } else if (k == "Tr") {
      cur->opacity = 1.0f - unit_interval(parse_float(tok[1], w, "Tr"), w, "Tr");
      cur->transmission = 1.0f - cur->opacity;
    } else {
      illum = static_cast<int>(parse_int(tok[1], w, "illum"));
    }
  });
  finish();
}

// One OBJ face vertex "i", "i/t", "i//n" or "i/t/n" -> 0-based position index.
std::uint32_t face_vertex(std::string_view s, std::size_t nv, std::size_t nt, std::size_t nn,
                          const Where& w) {
  std::array<std::string_view, 3> part{};
  int np = 0;
  std::size_t at = 0;
  while (np < 3) {
    const std::size_t sl = s.find('/', at);
    part[static_cast<std::size_t>(np++)] =
        s.substr(at, sl == std::string_view::npos ? std::string_view::npos : sl - at);
    if (sl == std::string_view::npos) break;
    at = sl + 1;
  }
  const std::array<std::size_t, 3> count{nv, nt, nn};
  const std::array<const char*, 3> what{"vertex", "texture coordinate", "normal"};
  std::uint32_t vi = 0;
  for (int k = 0; k < np; ++k) {
    const std::string_view p = part[static_cast<std::size_t>(k)];
    const char* kind = what[static_cast<std::size_t>(k)];
    if (p.empty()) {
      if (k == 0) fail(w, fmt::format("face vertex '{}' has no position index", clip(s)));
      if (k == 2 || np == 2)  // "i/" or "i/t/": a '/' with nothing after it
        fail(w, fmt::format("face vertex '{}' has an empty {} index", clip(s), kind));
      continue;  // "i//n"
    }
    const long i = parse_int(p, w, "face index");
    const long n = static_cast<long>(count[static_cast<std::size_t>(k)]);
    if (i == 0)
      fail(w, fmt::format("face vertex '{}': {} index 0 (OBJ counts from 1)", clip(s), kind));
    // i > 0: 1-based; i < 0: relative to the end. Compared before subtracting (no overflow).
    if ((i > 0 && i > n) || (i < 0 && i < -n))
      fail(w, n == 0 ? fmt::format("face vertex '{}': {} index {} out of range (no {} defined "
                                   "before this line)",
                                   clip(s), kind, i, kind)
                     : fmt::format("face vertex '{}': {} index {} out of range (1..{} or -1..-{} "
                                   "here)",
                                   clip(s), kind, i, n, n));
    const long r = i > 0 ? i - 1 : n + i;
    if (k == 0) vi = static_cast<std::uint32_t>(r);
  }
  return vi;
}

// Statements of the OBJ specification (and common extensions) that are read but not used.
bool known_obj_statement(std::string_view k) {
  static constexpr std::string_view kKnown[] = {
      "o",      "g",     "s",        "l",        "p",          "vp",        "mg",
      "usemap", "maplib", "lod",     "bevel",    "c_interp",   "d_interp",  "shadow_obj",
      "trace_obj", "cstype", "deg",  "bmat",     "step",       "curv",      "curv2",
      "surf",   "parm",  "trim",     "hole",     "scrv",       "sp",        "end",
      "con",    "ctech", "stech",    "call",     "csh"};
  return std::find(std::begin(kKnown), std::end(kKnown), k) != std::end(kKnown);
}

// Zero area: a repeated vertex or three collinear points (in double, from the float positions).
bool degenerate(const std::vector<glm::vec3>& pos, std::uint32_t a, std::uint32_t b,
                std::uint32_t c) {
  if (a == b || b == c || a == c) return true;
  const glm::dvec3 pa(pos[a]), pb(pos[b]), pc(pos[c]);
  const glm::dvec3 n = glm::cross(pb - pa, pc - pa);
  return n.x == 0.0 && n.y == 0.0 && n.z == 0.0;
}

// Checks every loader shares at the end: triangles present, not all of zero area, a finite
// extent. `label` names the file as the messages of that format do.
void finish_mesh(Mesh& m, const std::string& label, std::size_t degenerate_count,
                 const std::string& degenerate_where) {
  if (degenerate_count == m.triangles.size())
    throw std::runtime_error(fmt::format("{}: all {} triangles are degenerate (zero area)", label,
                                         m.triangles.size()));
  if (degenerate_count > 0)
    m.warnings.push_back(fmt::format(
        "{}: {} degenerate (zero-area) triangle{}{}; kept (a ray never hits them)", label,
        degenerate_count, degenerate_count == 1 ? "" : "s", degenerate_where));
  const Bounds b = m.bounds();
  const glm::vec3 s = b.size();
  if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.z))
    throw std::runtime_error(fmt::format(
        "{}: the extent of the mesh is not finite (coordinates from {} to {} overflow)", label,
        std::min({b.lo.x, b.lo.y, b.lo.z}), std::max({b.hi.x, b.hi.y, b.hi.z})));
}

}  // namespace

Mesh load_obj(const fs::path& path, const ObjOptions& opt) {
  const std::string text = slurp(path, "obj", kMaxMeshFileBytes);
  const fs::path folder = canonical_dir(path.parent_path());
  Mesh m;
  std::map<std::string, std::uint16_t, std::less<>> by_name;
  by_name[m.materials[0].name] = 0;
  std::set<fs::path> mtl_read;  // each .mtl is read once however often it is named
  std::size_t nt = 0, nn = 0, face_lines = 0;
  std::size_t unknown_lines = 0, first_unknown = 0;
  std::string first_unknown_token;
  std::size_t degenerate_count = 0, first_degenerate = 0;
  std::size_t unknown_usemtl = 0;      // usemtl lines naming no material read
  std::set<std::string> warned_usemtl;  // the names warned about
  std::uint16_t cur_mat = 0;
  std::vector<std::uint32_t> poly;
  // A material problem: an error when strict, else a warning (the default material is used).
  auto material_problem = [&](const std::string& msg, const char* consequence) {
    if (opt.strict_materials) throw std::runtime_error(msg);
    m.warnings.push_back(msg + consequence);
  };
  for_each_line(text, path, [&](std::size_t line, const std::vector<std::string_view>& tok) {
    const Where w{&path, line};
    const std::string_view k = tok[0];
    if (k == "v") {
      // x y z, x y z w, or x y z r g b (vertex colours, a common extension; not used).
      if (tok.size() < 4) fail(w, fmt::format("'v' needs x y z ({} values given)", tok.size() - 1));
      if (tok.size() == 6 || tok.size() > 7)
        fail(w, fmt::format("'v' with {} values; x y z, x y z w or x y z r g b expected",
                            tok.size() - 1));
      if (m.positions.size() >= kMaxVertices)
        fail(w, fmt::format("more than {} vertices", kMaxVertices));
      glm::vec3 p(parse_float(tok[1], w, "v x"), parse_float(tok[2], w, "v y"),
                  parse_float(tok[3], w, "v z"));
      if (tok.size() == 5) {
        const float h = parse_float(tok[4], w, "v w");
        if (h == 0.0f) fail(w, "'v' with w = 0");
        p /= h;
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
          fail(w, fmt::format("'v' divided by w = {} is not finite", h));
      } else if (tok.size() == 7) {
        for (std::size_t i = 4; i < 7; ++i) parse_float(tok[i], w, "v colour");
      }
      m.positions.push_back(p);
    } else if (k == "vt") {
      ++nt;
    } else if (k == "vn") {
      ++nn;
    } else if (k == "f") {
      ++face_lines;
      if (tok.size() < 4)
        fail(w, fmt::format("face with {} vertices; at least 3 needed", tok.size() - 1));
      if (m.triangles.size() + (tok.size() - 3) > kMaxTriangles)
        fail(w, fmt::format("more than {} triangles", kMaxTriangles));
      poly.clear();
      for (std::size_t i = 1; i < tok.size(); ++i)
        poly.push_back(face_vertex(tok[i], m.positions.size(), nt, nn, w));
      for (std::size_t i = 1; i + 1 < poly.size(); ++i) {
        if (degenerate(m.positions, poly[0], poly[i], poly[i + 1]) && degenerate_count++ == 0)
          first_degenerate = line;
        m.triangles.push_back({poly[0], poly[i], poly[i + 1]});
        m.material_of.push_back(cur_mat);
      }
    } else if (k == "mtllib") {
      if (tok.size() < 2) fail(w, "mtllib without a file name");
      for (std::size_t i = 1; i < tok.size(); ++i) {
        const std::string_view name = tok[i];
        std::string why;
        fs::path mp;
        if (name.size() > kMaxNameLength) {
          why = fmt::format("a name of {} characters", name.size());
        } else if (fs::path(std::string(name)).is_absolute()) {
          mp = fs::path(std::string(name));
          why = "an absolute path; only files in the OBJ's folder are read";
        } else {
          mp = path.parent_path() / std::string(name);
          if (!inside(folder, mp)) {
            why = fmt::format("outside the OBJ's folder '{}'", folder.string());
          } else {
            try {
              const std::uint64_t size = tlm::check_input_file(mp, "");
              if (size > kMaxMtlBytes)
                why = fmt::format("{} bytes, above the limit of {} bytes", size, kMaxMtlBytes);
            } catch (const std::exception& e) {
              why = e.what();
            }
          }
        }
        std::string mtl_text;
        if (why.empty()) {
          std::error_code ec;
          const fs::path canon = fs::weakly_canonical(mp, ec);
          if (!mtl_read.insert(ec ? mp : canon).second) continue;  // read already
          if (!tlm::read_regular_file(mp, kMaxMtlBytes, mtl_text, why)) why = "cannot read: " + why;
        }
        if (!why.empty()) {
          material_problem(
              fmt::format("{}: mtllib '{}' not read ({}): {}", w.str(), clip(name),
                          mp.empty() ? std::string("-") : mp.string(), why),
              "; its materials get the default material");
          continue;
        }
        read_mtl(mp, mtl_text, m.materials, by_name);
      }
    } else if (k == "usemtl") {
      if (tok.size() < 2) fail(w, "usemtl without a name");
      const auto it = by_name.find(tok[1]);
      if (it == by_name.end()) {
        cur_mat = 0;
        ++unknown_usemtl;
        // One warning per name (its first use), for the first few names; the rest counted.
        if (opt.strict_materials || (warned_usemtl.size() < kMaxItemWarnings &&
                                     warned_usemtl.insert(std::string(tok[1])).second))
          material_problem(fmt::format("{}: usemtl '{}' names no material read", w.str(),
                                       clip(tok[1])),
                           "; the default material is used");
      } else {
        cur_mat = it->second;
      }
    } else if (!known_obj_statement(k)) {
      if (unknown_lines++ == 0) {
        first_unknown = line;
        first_unknown_token = clip(k);
      }
    }
  });
  const std::string label = path.string();
  if (unknown_usemtl > warned_usemtl.size())
    m.warnings.push_back(fmt::format(
        "{}: {} usemtl lines in all name no material read (the first use of each of {} names "
        "is warned above)",
        label, unknown_usemtl, warned_usemtl.size()));
  if (m.triangles.empty())
    throw std::runtime_error(fmt::format(
        "{}: no triangles ({} vertex lines, {} face lines, {} lines not understood{})", label,
        m.positions.size(), face_lines, unknown_lines,
        unknown_lines ? fmt::format(", the first at line {}: '{}'", first_unknown,
                                    first_unknown_token)
                      : std::string()));
  if (unknown_lines > 0)
    m.warnings.push_back(fmt::format(
        "{}: {} line{} not understood (the first at line {}: '{}'); ignored", label, unknown_lines,
        unknown_lines == 1 ? "" : "s", first_unknown, first_unknown_token));
  finish_mesh(m, label, degenerate_count,
              degenerate_count ? fmt::format(", the first at line {}", first_degenerate) : "");
  return m;
}

// ---------------------------------------------------------------- glTF

namespace {

// A number in a material extension: `def` when the extension or the key is absent (the glTF
// default), an error naming the key when it is present but not a number.
double ext_number(const tinygltf::Material& mat, const char* ext, const char* key, double def,
                  const fs::path& path) {
  const auto it = mat.extensions.find(ext);
  if (it == mat.extensions.end() || !it->second.IsObject() || !it->second.Has(key)) return def;
  const tinygltf::Value& v = it->second.Get(key);
  if (!v.IsNumber() && !v.IsInt())
    throw std::runtime_error(fmt::format("gltf '{}': material '{}' {}.{} is not a number",
                                         path.string(), mat.name, ext, key));
  return v.GetNumberAsDouble();
}

Material from_gltf(const tinygltf::Material& g, const fs::path& path) {
  const auto& pbr = g.pbrMetallicRoughness;
  if (pbr.baseColorFactor.size() != 4)
    throw std::runtime_error(fmt::format("gltf '{}': material '{}' baseColorFactor needs 4 values",
                                         path.string(), g.name));
  const glm::vec3 base(static_cast<float>(pbr.baseColorFactor[0]),
                       static_cast<float>(pbr.baseColorFactor[1]),
                       static_cast<float>(pbr.baseColorFactor[2]));
  const float metal = std::clamp(static_cast<float>(pbr.metallicFactor), 0.0f, 1.0f);
  const float rough = std::clamp(static_cast<float>(pbr.roughnessFactor), 0.0f, 1.0f);
  Material m;
  m.name = g.name.empty() ? "gltf" : g.name;
  // glTF 2.0 KHR_materials_ior: default 1.5; KHR_materials_transmission: default 0.
  m.refractive_index = static_cast<float>(ext_number(g, "KHR_materials_ior", "ior", 1.5, path));
  if (m.refractive_index < 1.0f)
    throw std::runtime_error(fmt::format("gltf '{}': material '{}' ior {} below 1", path.string(),
                                         m.name, m.refractive_index));
  m.transmission = std::clamp(static_cast<float>(ext_number(g, "KHR_materials_transmission",
                                                            "transmissionFactor", 0.0, path)),
                              0.0f, 1.0f) *
                   (1.0f - metal);
  // Dielectric reflectance at normal incidence from the ior, ((n-1)/(n+1))^2 (0.04 at 1.5, the
  // glTF specification's value); metals reflect with their base colour.
  const float f = (m.refractive_index - 1.0f) / (m.refractive_index + 1.0f);
  const glm::vec3 f0 = glm::mix(glm::vec3(f * f), base, metal);
  m.diffuse = base * (1.0f - metal) * (1.0f - m.transmission);
  m.specular = f0;
  // Roughness to a Phong exponent through the Beckmann/Blinn-Phong equivalence
  // n = 2 / alpha^2 - 2 with alpha = roughness^2 (Walter et al. 2007; glTF's alpha).
  const float alpha = std::max(rough * rough, 1e-2f);
  m.specular_exponent = std::clamp(2.0f / (alpha * alpha) - 2.0f, 1.0f, 10000.0f);
  // Mirror reflection for smooth surfaces: F0's strength fading out with roughness.
  m.reflectivity =
      std::clamp(std::max({f0.r, f0.g, f0.b}) * (1.0f - rough) * (1.0f - rough), 0.0f, 1.0f);
  m.opacity = g.alphaMode == "OPAQUE"
                  ? 1.0f
                  : std::clamp(static_cast<float>(pbr.baseColorFactor[3]), 0.0f, 1.0f);
  return m;
}

glm::dmat4 local_matrix(const tinygltf::Node& n) {
  if (n.matrix.size() == 16) return glm::make_mat4(n.matrix.data());  // column-major
  glm::dmat4 t(1.0), r(1.0), s(1.0);
  if (n.translation.size() == 3)
    t = glm::translate(glm::dmat4(1.0),
                       glm::dvec3(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4)  // glTF quaternion order x, y, z, w
    r = glm::mat4_cast(glm::dquat(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]));
  if (n.scale.size() == 3)
    s = glm::scale(glm::dmat4(1.0), glm::dvec3(n.scale[0], n.scale[1], n.scale[2]));
  return t * r * s;
}

std::string lower_ext(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

// ---- glTF: the JSON outline, checked before tinygltf sees the file
//
// tinygltf stores the JSON's integers as int (int64 truncated: 4294967296 becomes 0) or size_t
// (a negative or fractional optional value is silently replaced by the default: a byteOffset of
// -4 reads from 0), and reads bufferView images without a bounds check. So the loader parses the
// JSON once more, keeping only the arrays it checks, and refuses such values itself.

constexpr std::uint64_t kMaxId = 0x7fffffff;                // an index into a glTF array
constexpr std::uint64_t kMaxByteValue = std::uint64_t{1} << 53;  // offsets, lengths, counts
constexpr int kMaxJsonDepth = 64;
constexpr std::size_t kMaxUriLength = 4096;
constexpr std::size_t kMaxNodeVisits = 1'000'000;

using json = nlohmann::json;

std::string gltf_label(const fs::path& path) { return fmt::format("gltf '{}'", path.string()); }

[[noreturn]] void gltf_fail(const fs::path& path, const std::string& what) {
  throw std::runtime_error(fmt::format("{}: {}", gltf_label(path), what));
}

// The data-URI prefixes tinygltf decodes (anything else starting "data:" it would take as a
// file name).
bool known_data_uri(std::string_view uri) {
  static constexpr std::string_view kPrefixes[] = {
      "data:application/octet-stream;base64,", "data:image/jpeg;base64,",
      "data:image/png;base64,",                "data:image/bmp;base64,",
      "data:image/gif;base64,",                "data:text/plain;base64,",
      "data:application/gltf-buffer;base64,"};
  for (std::string_view p : kPrefixes)
    if (uri.substr(0, p.size()) == p) return true;
  return false;
}

// The parts of the glTF JSON the checks need: every top-level array the loader or tinygltf
// indexes with values from the file. Other members, extras and extensions are dropped while
// parsing; data URIs are cut to their prefix; nesting deeper than kMaxJsonDepth is refused
// (tinygltf converts extras recursively: a deep one would overflow the stack).
json gltf_outline(const char* data, std::size_t size, const fs::path& path) {
  static constexpr std::string_view kKept[] = {"scene",       "scenes",    "nodes",
                                               "meshes",      "accessors", "bufferViews",
                                               "buffers",     "images"};
  const json::parser_callback_t keep = [&path](int depth, json::parse_event_t ev, json& v) {
    if (depth > kMaxJsonDepth)
      gltf_fail(path, fmt::format("JSON nested deeper than {} levels", kMaxJsonDepth));
    if (ev == json::parse_event_t::key) {
      const auto& k = v.get_ref<const std::string&>();
      if (depth == 1) return std::find(std::begin(kKept), std::end(kKept), k) != std::end(kKept);
      return k != "extras" && k != "extensions";
    }
    if (ev == json::parse_event_t::value && v.is_string()) {
      const auto& s = v.get_ref<const std::string&>();
      if (s.size() > 64 && s.compare(0, 5, "data:") == 0)
        v = s.substr(0, 64);
      else if (s.size() > kMaxUriLength + 1)
        v = s.substr(0, kMaxUriLength + 1);
    }
    return true;
  };
  try {
    json j = json::parse(data, data + size, keep);
    if (!j.is_object()) gltf_fail(path, "the JSON is not an object");
    return j;
  } catch (const json::exception& e) {
    gltf_fail(path, fmt::format("not valid JSON: {}", clip(e.what(), 200)));
  }
}

// A non-negative integer, refused when negative, fractional, not a number or above `max`.
// `name` names the value ("accessor 3 byteOffset").
std::uint64_t json_uint_value(const json& v, const std::string& name, std::uint64_t max,
                              const fs::path& path) {
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > max) gltf_fail(path, fmt::format("{} = {} is out of range (at most {})", name, u, max));
    return u;
  }
  if (v.is_number_integer())
    gltf_fail(path, fmt::format("{} = {} is negative", name, v.get<std::int64_t>()));
  if (v.is_number_float())
    gltf_fail(path, fmt::format("{} = {} is not an integer", name, v.get<double>()));
  gltf_fail(path, fmt::format("{} is not a number (found a JSON {})", name, v.type_name()));
}

// An optional member of object `o` as json_uint_value; nullopt when absent. `what` names the
// object ("accessor 3"; empty for the top level).
std::optional<std::uint64_t> json_uint(const json& o, const std::string& key,
                                       const std::string& what, std::uint64_t max,
                                       const fs::path& path) {
  if (!o.is_object()) return std::nullopt;
  const auto it = o.find(key);
  if (it == o.end()) return std::nullopt;
  return json_uint_value(*it, what.empty() ? key : what + " " + key, max, path);
}

// An optional array member of indices.
void json_id_array(const json& o, const char* key, const std::string& what,
                   const fs::path& path) {
  if (!o.is_object() || !o.contains(key)) return;
  const json& a = o[key];
  if (!a.is_array()) gltf_fail(path, fmt::format("{} {} is not an array", what, key));
  for (std::size_t i = 0; i < a.size(); ++i)
    json_uint_value(a[i], fmt::format("{} {}[{}]", what, key, i), kMaxId, path);
}

// The elements of a top-level array, or none.
const json& json_array(const json& j, const char* key) {
  static const json kEmpty = json::array();
  const auto it = j.find(key);
  return it != j.end() && it->is_array() ? *it : kEmpty;
}

// tinygltf's percent-decoding of a URI ('+' is a space, %XX a byte).
std::string url_decode(std::string_view s) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return 0;
  };
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out += ' ';
    } else if (s[i] == '%' && s.size() > i + 2) {
      out += static_cast<char>((hex(s[i + 1]) << 4) | hex(s[i + 2]));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

// What the file-system callbacks given to tinygltf may read: the external buffers and images
// the outline named, each checked (confined to the glTF's folder, a regular file, bounded).
struct GltfFiles {
  fs::path folder;               // the glTF's folder, canonical
  std::set<fs::path> buffers;    // canonical paths of external buffer files
  std::set<fs::path> images;     // canonical paths of external images (never read)
  std::uint64_t declared = 0;    // the buffer files' sizes, summed
  std::uint64_t read = 0;        // bytes read so far
};

fs::path canonical_or_empty(const std::string& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(fs::path(p), ec);
  return ec ? fs::path() : c;
}

// Resolves and checks one external URI; throws naming the object, the URI and the glTF.
void check_uri(const json& uri_value, const std::string& what, bool is_buffer, GltfFiles& files,
               const fs::path& path) {
  if (!uri_value.is_string()) gltf_fail(path, fmt::format("{} uri is not a string", what));
  const auto& uri = uri_value.get_ref<const std::string&>();
  auto refuse = [&](const std::string& why) {
    gltf_fail(path, fmt::format("{} uri '{}': {}", what, clip(uri), why));
  };
  if (known_data_uri(uri)) return;
  if (uri.compare(0, 5, "data:") == 0)
    refuse("a data URI of a media type that is not decoded (base64 octet-stream, "
           "gltf-buffer, or an image type expected)");
  if (uri.empty()) refuse("empty");
  if (uri.size() > kMaxUriLength) refuse(fmt::format("longer than {} characters", kMaxUriLength));
  const std::string decoded = url_decode(uri);
  if (std::any_of(decoded.begin(), decoded.end(),
                  [](char c) { return static_cast<unsigned char>(c) < 0x20; }))
    refuse("contains control characters");
  if (decoded.find("://") != std::string::npos)
    refuse("a URL; only files in the glTF's folder are read");
  const fs::path rel(decoded);
  if (rel.is_absolute() || rel.has_root_path() || decoded[0] == '/' || decoded[0] == '\\')
    refuse("an absolute path; only files in the glTF's folder are read");
  const fs::path p = (path.parent_path().empty() ? fs::path(".") : path.parent_path()) / rel;
  if (!inside(files.folder, p))
    refuse(fmt::format("resolves outside the glTF's folder '{}'", files.folder.string()));
  const fs::path canon = canonical_or_empty(p.string());
  if (canon.empty()) refuse("cannot be resolved");
  if (!is_buffer) {
    // Images are not used: never read or decoded. A missing one is tinygltf's warning; one that
    // is there must still be a regular file.
    std::error_code ec;
    if (!fs::exists(p, ec)) return;
    try {
      tlm::check_input_file(p, "");
    } catch (const std::exception& e) {
      refuse(e.what());
    }
    files.images.insert(canon);
    return;
  }
  std::uint64_t size = 0;
  try {
    size = tlm::check_input_file(p, "");
  } catch (const std::exception& e) {
    refuse(e.what());
  }
  if (size > kMaxExternalFileBytes)
    refuse(fmt::format("{} bytes, above the limit of {} bytes for a buffer file", size,
                       kMaxExternalFileBytes));
  if (files.buffers.insert(canon).second) {
    files.declared += size;
    if (files.declared > kMaxExternalTotalBytes)
      refuse(fmt::format("the buffer files add up to {} bytes, above the limit of {} bytes",
                         files.declared, kMaxExternalTotalBytes));
  }
}

// Whether bytes [offset, offset + length) lie within `size` bytes (no overflow).
bool within(std::uint64_t offset, std::uint64_t length, std::uint64_t size) {
  return offset <= size && length <= size - offset;
}

void check_outline(const json& j, const fs::path& path, GltfFiles& files) {
  json_uint(j, "scene", "", kMaxId, path);
  const json& scenes = json_array(j, "scenes");
  for (std::size_t s = 0; s < scenes.size(); ++s)
    json_id_array(scenes[s], "nodes", fmt::format("scene {}", s), path);
  const json& nodes = json_array(j, "nodes");
  for (std::size_t n = 0; n < nodes.size(); ++n) {
    const std::string what = fmt::format("node {}", n);
    json_uint(nodes[n], "mesh", what, kMaxId, path);
    json_id_array(nodes[n], "children", what, path);
  }
  const json& meshes = json_array(j, "meshes");
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const json& prims = json_array(meshes[m], "primitives");
    for (std::size_t p = 0; p < prims.size(); ++p) {
      const std::string what = fmt::format("mesh {} primitive {}", m, p);
      json_uint(prims[p], "indices", what, kMaxId, path);
      json_uint(prims[p], "material", what, kMaxId, path);
      json_uint(prims[p], "mode", what, 6, path);
      if (prims[p].is_object() && prims[p].contains("attributes")) {
        const json& attr = prims[p]["attributes"];
        if (!attr.is_object()) gltf_fail(path, fmt::format("{} attributes is not an object", what));
        for (const auto& [name, value] : attr.items())
          json_uint_value(value, fmt::format("{} attribute {}", what, clip(name)), kMaxId, path);
      }
    }
  }
  const json& accessors = json_array(j, "accessors");
  for (std::size_t a = 0; a < accessors.size(); ++a) {
    const std::string what = fmt::format("accessor {}", a);
    json_uint(accessors[a], "bufferView", what, kMaxId, path);
    json_uint(accessors[a], "byteOffset", what, kMaxByteValue, path);
    json_uint(accessors[a], "count", what, kMaxByteValue, path);
    json_uint(accessors[a], "componentType", what, kMaxId, path);
  }
  const json& buffers = json_array(j, "buffers");
  std::vector<std::optional<std::uint64_t>> buffer_length(buffers.size());
  for (std::size_t b = 0; b < buffers.size(); ++b) {
    const std::string what = fmt::format("buffer {}", b);
    buffer_length[b] = json_uint(buffers[b], "byteLength", what, kMaxByteValue, path);
    if (buffers[b].is_object() && buffers[b].contains("uri"))
      check_uri(buffers[b]["uri"], what, true, files, path);
  }
  // Views within their buffers' declared lengths already here: tinygltf hands bufferView images
  // to the image loader without checking.
  const json& views = json_array(j, "bufferViews");
  for (std::size_t v = 0; v < views.size(); ++v) {
    const std::string what = fmt::format("bufferView {}", v);
    const auto buffer = json_uint(views[v], "buffer", what, kMaxId, path);
    const std::uint64_t offset =
        json_uint(views[v], "byteOffset", what, kMaxByteValue, path).value_or(0);
    const auto length = json_uint(views[v], "byteLength", what, kMaxByteValue, path);
    json_uint(views[v], "byteStride", what, 252, path);
    if (length && *length == 0) gltf_fail(path, fmt::format("{} byteLength is 0", what));
    if (buffer && length && *buffer < buffer_length.size() && buffer_length[*buffer] &&
        !within(offset, *length, *buffer_length[*buffer]))
      gltf_fail(path, fmt::format("{} spans bytes {}..{} of buffer {}, which has {} bytes", what,
                                  offset, offset + *length, *buffer, *buffer_length[*buffer]));
  }
  const json& images = json_array(j, "images");
  for (std::size_t i = 0; i < images.size(); ++i) {
    const std::string what = fmt::format("image {}", i);
    json_uint(images[i], "bufferView", what, kMaxId, path);
    if (images[i].is_object() && images[i].contains("uri"))
      check_uri(images[i]["uri"], what, false, files, path);
  }
}

// ---- glTF: tinygltf's callbacks

bool fs_exists(const std::string& p, void* user) {
  const auto& f = *static_cast<const GltfFiles*>(user);
  const fs::path c = canonical_or_empty(p);
  return !c.empty() && (f.buffers.count(c) || f.images.count(c));
}

std::string fs_expand(const std::string& p, void*) { return p; }  // no ~ or $VAR expansion

bool fs_read(std::vector<unsigned char>* out, std::string* err, const std::string& p, void* user) {
  auto& f = *static_cast<GltfFiles*>(user);
  const fs::path c = canonical_or_empty(p);
  if (c.empty() || !inside(f.folder, c)) {
    if (err) *err += "outside the glTF's folder";
    return false;
  }
  if (!f.buffers.count(c)) {
    if (f.images.count(c)) {  // an image: not used, so not read (one placeholder byte)
      out->assign(1, 0);
      return true;
    }
    if (err) *err += "not a file the glTF names as a buffer";
    return false;
  }
  std::string why;
  const std::uint64_t left = kMaxExternalTotalBytes - std::min(f.read, kMaxExternalTotalBytes);
  if (!tlm::read_regular_file(c, std::min(kMaxExternalFileBytes, left), *out, why)) {
    if (err) *err += why;
    return false;
  }
  f.read += out->size();
  return true;
}

bool fs_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing is disabled";
  return false;
}

bool ignore_image(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                  const unsigned char*, int, void*) {
  return true;  // the loader uses no textures: nothing is decoded
}

// tinygltf's error or warning text for a message: a few lines, each clipped (it can quote a
// whole data URI).
std::string tidy(const std::string& s) {
  std::string out;
  std::size_t lines = 0, at = 0;
  while (at < s.size()) {
    std::size_t nl = s.find('\n', at);
    if (nl == std::string::npos) nl = s.size();
    const std::string_view l(s.data() + at, nl - at);
    at = nl + 1;
    if (l.empty()) continue;
    if (++lines > 5) continue;
    if (!out.empty()) out += "; ";
    out += clip(l, 200);
  }
  if (lines > 5) out += fmt::format("; ({} more)", lines - 5);
  return out;
}

// The GLB container (glTF 2.0 sec. 4.4), checked more strictly than tinygltf 2.7 does (its BIN
// chunk check lets the chunk run 8 bytes past the file). Returns the JSON chunk.
std::string_view glb_json(std::string_view bytes, const fs::path& path) {
  auto u32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (std::size_t i = 4; i-- > 0;) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
    return v;
  };
  const std::uint64_t size = bytes.size();
  if (size < 20)
    gltf_fail(path, fmt::format("{} bytes, too short for a GLB (20 bytes of header)", size));
  if (bytes.compare(0, 4, "glTF") != 0) gltf_fail(path, "not a GLB (no 'glTF' magic)");
  if (u32(4) != 2) gltf_fail(path, fmt::format("GLB version {}, 2 expected", u32(4)));
  const std::uint64_t length = u32(8), json_length = u32(12);
  if (length > size || length < 20)
    gltf_fail(path, fmt::format("GLB length {} does not fit the file ({} bytes)", length, size));
  if (u32(16) != 0x4E4F534A) gltf_fail(path, "GLB: the first chunk is not JSON");
  if (json_length == 0 || json_length > length - 20)
    gltf_fail(path, fmt::format("GLB JSON chunk of {} bytes does not fit the GLB ({} bytes)",
                                json_length, length));
  const std::uint64_t bin_at = 20 + json_length;
  if (bin_at < length) {
    if (length - bin_at < 8)
      gltf_fail(path, fmt::format("GLB: {} bytes after the JSON chunk, too few for a chunk header",
                                  length - bin_at));
    const std::uint64_t bin_length = u32(static_cast<std::size_t>(bin_at));
    if (bin_length > length - bin_at - 8)
      gltf_fail(path, fmt::format("GLB BIN chunk of {} bytes runs past the GLB ({} bytes left)",
                                  bin_length, length - bin_at - 8));
  }
  return std::string_view(bytes.data() + 20, static_cast<std::size_t>(json_length));
}

// ---- glTF: the model after tinygltf

// Where accessor `index` lies, checked: its bufferView within its buffer's data, and
// byteOffset + stride * (count - 1) + element size within the view (not just the buffer).
struct AccessorLayout {
  const unsigned char* base = nullptr;  // its first element
  std::size_t stride = 0;
  int comp_size = 0;
  int components = 0;
};

// bufferView `vi`'s buffer, checked: it exists and holds the view's bytes.
const tinygltf::Buffer& view_buffer(const tinygltf::Model& m, std::size_t vi,
                                    const fs::path& path) {
  const auto& bv = m.bufferViews[vi];
  if (bv.buffer < 0 || bv.buffer >= static_cast<int>(m.buffers.size()))
    gltf_fail(path, fmt::format("bufferView {} buffer {} does not exist", vi, bv.buffer));
  const auto& buf = m.buffers[static_cast<std::size_t>(bv.buffer)];
  if (!within(bv.byteOffset, bv.byteLength, buf.data.size()))
    gltf_fail(path,
              fmt::format("bufferView {} spans bytes {}..{} of buffer {}, which has {} bytes", vi,
                          bv.byteOffset, bv.byteOffset + bv.byteLength, bv.buffer,
                          buf.data.size()));
  return buf;
}

AccessorLayout accessor_layout(const tinygltf::Model& m, std::size_t index, const fs::path& path,
                               const char* what) {
  const tinygltf::Accessor& acc = m.accessors[index];
  const std::string name = fmt::format("{}accessor {}", what, index);
  if (acc.bufferView < 0 || acc.bufferView >= static_cast<int>(m.bufferViews.size()))
    gltf_fail(path, fmt::format("{} has no buffer view", name));
  const auto vi = static_cast<std::size_t>(acc.bufferView);
  const auto& bv = m.bufferViews[vi];
  const auto& buf = view_buffer(m, vi, path);
  AccessorLayout l;
  l.comp_size = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(acc.componentType));
  l.components = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(acc.type));
  const int s = acc.ByteStride(bv);
  if (l.comp_size <= 0 || l.components <= 0 || s <= 0)
    gltf_fail(path, fmt::format("{} has a bad type or stride", name));
  const auto element =
      static_cast<std::uint64_t>(l.comp_size) * static_cast<std::uint64_t>(l.components);
  l.stride = static_cast<std::size_t>(s);
  if (l.stride < element)
    gltf_fail(path, fmt::format("{}: bufferView {} byteStride {} is smaller than its {}-byte "
                                "elements",
                                name, vi, l.stride, element));
  if (acc.count > 0) {
    // count and byteOffset are at most 2^53 (the outline), the stride at most 252: no overflow.
    const std::uint64_t need = acc.byteOffset + l.stride * (acc.count - 1) + element;
    if (acc.byteOffset > kMaxByteValue || acc.count > kMaxByteValue || need > bv.byteLength)
      gltf_fail(path, fmt::format("{} (byteOffset {}, {} x {} bytes, stride {}) needs bytes "
                                  "0..{} of bufferView {}, which has {} bytes",
                                  name, acc.byteOffset, acc.count, element, l.stride, need, vi,
                                  bv.byteLength));
  }
  l.base = buf.data.data() + bv.byteOffset + acc.byteOffset;
  return l;
}

// Every bufferView and every accessor with a view, whether a primitive uses it or not.
void check_model(const tinygltf::Model& m, const fs::path& path) {
  for (std::size_t v = 0; v < m.bufferViews.size(); ++v) view_buffer(m, v, path);
  for (std::size_t a = 0; a < m.accessors.size(); ++a)
    if (m.accessors[a].bufferView >= 0 && !m.accessors[a].sparse.isSparse)
      accessor_layout(m, a, path, "");
}

// Element i of an accessor as up to 4 doubles (normalised integers are not used for
// positions/indices, so integers are taken as they are).
struct AccessorReader {
  const tinygltf::Accessor& acc;
  AccessorLayout layout;

  AccessorReader(const tinygltf::Model& m, int index, const fs::path& path, const char* what)
      : acc(checked(m, index, path, what)) {
    if (acc.sparse.isSparse)
      gltf_fail(path, fmt::format("sparse {} accessor {} not supported", what, index));
    layout = accessor_layout(m, static_cast<std::size_t>(index), path,
                             fmt::format("{} ", what).c_str());
  }
  static const tinygltf::Accessor& checked(const tinygltf::Model& m, int index,
                                           const fs::path& path, const char* what) {
    if (index < 0 || index >= static_cast<int>(m.accessors.size()))
      gltf_fail(path, fmt::format("{} accessor {} does not exist", what, index));
    return m.accessors[static_cast<std::size_t>(index)];
  }
  double component(std::size_t i, int c) const {
    const unsigned char* p =
        layout.base + i * layout.stride + static_cast<std::size_t>(c * layout.comp_size);
    switch (acc.componentType) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return *p;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        std::uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      default:
        return 0.0;
    }
  }
};

// What the scene walk counts, for the limits and the final messages.
struct GltfWalk {
  std::vector<char> on_path;  // per node: an ancestor of the node being visited
  std::size_t visits = 0;
  std::size_t primitives = 0, skipped = 0, degenerate = 0;
  std::string first_degenerate;
};

void add_primitive(const tinygltf::Model& model, const tinygltf::Primitive& prim,
                   const glm::dmat4& xf, const fs::path& path, Mesh& out, std::size_t mesh_index,
                   std::size_t prim_index, int node, GltfWalk& walk) {
  ++walk.primitives;
  const std::string where = fmt::format("mesh {} primitive {}", mesh_index, prim_index);
  const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
  if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
      mode != TINYGLTF_MODE_TRIANGLE_FAN) {
    ++walk.skipped;
    if (walk.skipped <= kMaxItemWarnings)
      out.warnings.push_back(fmt::format("{}: {} has mode {} (not triangles); skipped",
                                         gltf_label(path), where, mode));
    return;
  }
  const auto pos_it = prim.attributes.find("POSITION");
  if (pos_it == prim.attributes.end()) gltf_fail(path, fmt::format("{} has no POSITION", where));
  AccessorReader pos(model, pos_it->second, path, "POSITION");
  if (pos.acc.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT || pos.acc.type != TINYGLTF_TYPE_VEC3)
    gltf_fail(path, fmt::format("{} POSITION is not float VEC3", where));
  if (pos.acc.count == 0) {
    ++walk.skipped;
    if (walk.skipped <= kMaxItemWarnings)
      out.warnings.push_back(fmt::format("{}: {} has no vertices (POSITION count 0); skipped",
                                         gltf_label(path), where));
    return;
  }
  if (pos.acc.count > kMaxVertices - out.positions.size())
    gltf_fail(path, fmt::format("{} (node {}): more than {} vertices in the scene", where, node,
                                kMaxVertices));
  const auto first = static_cast<std::uint32_t>(out.positions.size());
  for (std::size_t i = 0; i < pos.acc.count; ++i) {
    const glm::dvec4 p =
        xf * glm::dvec4(pos.component(i, 0), pos.component(i, 1), pos.component(i, 2), 1.0);
    const glm::vec3 q(static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z));
    if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
      gltf_fail(path, fmt::format("{} (node {}) vertex {} is not finite as a float after the "
                                  "node transforms ({}, {}, {})",
                                  where, node, i, p.x, p.y, p.z));
    out.positions.push_back(q);
  }
  std::vector<std::uint32_t> idx;
  if (prim.indices >= 0) {
    AccessorReader ind(model, prim.indices, path, "indices");
    if (ind.acc.type != TINYGLTF_TYPE_SCALAR ||
        (ind.acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
         ind.acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
         ind.acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
      gltf_fail(path, fmt::format("{} indices are not unsigned scalars", where));
    for (std::size_t i = 0; i < ind.acc.count; ++i) {
      const auto v = static_cast<std::uint64_t>(ind.component(i, 0));
      if (v >= pos.acc.count)
        gltf_fail(path, fmt::format("{} index {} = {} out of range (0..{})", where, i, v,
                                    pos.acc.count - 1));
      idx.push_back(static_cast<std::uint32_t>(v));
    }
  } else {
    for (std::size_t i = 0; i < pos.acc.count; ++i) idx.push_back(static_cast<std::uint32_t>(i));
  }
  std::uint16_t mat = 0;
  if (prim.material >= 0) {
    if (prim.material >= static_cast<int>(model.materials.size()))
      gltf_fail(path, fmt::format("{} material {} does not exist", where, prim.material));
    mat = static_cast<std::uint16_t>(prim.material + 1);  // 0 is the default material
  }
  const std::size_t n_tri = mode == TINYGLTF_MODE_TRIANGLES
                                ? idx.size() / 3
                                : (idx.size() >= 3 ? idx.size() - 2 : 0);
  if (n_tri > kMaxTriangles - out.triangles.size())
    gltf_fail(path, fmt::format("{} (node {}): more than {} triangles in the scene", where, node,
                                kMaxTriangles));
  // A mirroring transform flips the winding; keep triangles front-facing as authored.
  const bool flip = glm::determinant(glm::dmat3(xf)) < 0.0;
  auto emit = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    if (flip) std::swap(b, c);
    if (degenerate(out.positions, first + a, first + b, first + c) && walk.degenerate++ == 0)
      walk.first_degenerate = fmt::format(", the first in {}", where);
    out.triangles.push_back({first + a, first + b, first + c});
    out.material_of.push_back(mat);
  };
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    if (idx.size() % 3 != 0)
      gltf_fail(path, fmt::format("{} has {} indices, not a multiple of 3", where, idx.size()));
    for (std::size_t i = 0; i + 2 < idx.size(); i += 3) emit(idx[i], idx[i + 1], idx[i + 2]);
  } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
    for (std::size_t i = 0; i + 2 < idx.size(); ++i)
      if (i % 2 == 0)
        emit(idx[i], idx[i + 1], idx[i + 2]);
      else
        emit(idx[i + 1], idx[i], idx[i + 2]);
  } else {
    for (std::size_t i = 1; i + 1 < idx.size(); ++i) emit(idx[0], idx[i], idx[i + 1]);
  }
}

void add_node(const tinygltf::Model& model, int node, const glm::dmat4& parent,
              const fs::path& path, Mesh& out, int depth, GltfWalk& walk) {
  if (node < 0 || node >= static_cast<int>(model.nodes.size()))
    gltf_fail(path, fmt::format("node {} does not exist", node));
  const auto ni = static_cast<std::size_t>(node);
  if (walk.on_path[ni])
    gltf_fail(path,
              fmt::format("node {} is its own ancestor (a cycle in the node hierarchy)", node));
  if (depth > 256) gltf_fail(path, "node hierarchy deeper than 256");
  if (++walk.visits > kMaxNodeVisits)
    gltf_fail(path, fmt::format("the node hierarchy expands to more than {} node instances "
                                "(children shared many times over)",
                                kMaxNodeVisits));
  const tinygltf::Node& n = model.nodes[ni];
  const glm::dmat4 xf = parent * local_matrix(n);
  if (n.mesh >= 0) {
    if (n.mesh >= static_cast<int>(model.meshes.size()))
      gltf_fail(path, fmt::format("node {} mesh {} does not exist", node, n.mesh));
    const auto& mesh = model.meshes[static_cast<std::size_t>(n.mesh)];
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p)
      add_primitive(model, mesh.primitives[p], xf, path, out, static_cast<std::size_t>(n.mesh), p,
                    node, walk);
  }
  walk.on_path[ni] = 1;
  for (int c : n.children) add_node(model, c, xf, path, out, depth + 1, walk);
  walk.on_path[ni] = 0;
}

}  // namespace

Mesh load_gltf(const fs::path& path) {
  const bool binary = lower_ext(path) == ".glb";
  // Read here, not by tinygltf: check_input_file before anything is opened, the size limit
  // before anything is read.
  std::string bytes = slurp(path, "gltf", kMaxMeshFileBytes);
  const std::size_t size = bytes.size();
  const std::string_view json_text =
      binary ? glb_json(std::string_view(bytes.data(), size), path)
             : std::string_view(bytes.data(), size);
  GltfFiles files;
  files.folder = canonical_dir(path.parent_path());
  check_outline(gltf_outline(json_text.data(), json_text.size(), path), path, files);

  tinygltf::TinyGLTF loader;
  tinygltf::FsCallbacks callbacks{};
  callbacks.FileExists = &fs_exists;
  callbacks.ExpandFilePath = &fs_expand;
  callbacks.ReadWholeFile = &fs_read;
  callbacks.WriteWholeFile = &fs_write;
  callbacks.user_data = &files;
  loader.SetFsCallbacks(callbacks);
  loader.SetImageLoader(&ignore_image, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const std::string base_dir = path.parent_path().empty() ? "." : path.parent_path().string();
  const bool ok =
      binary ? loader.LoadBinaryFromMemory(&model, &err, &warn,
                                           reinterpret_cast<const unsigned char*>(bytes.data()),
                                           static_cast<unsigned int>(size), base_dir)
             : loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(),
                                          static_cast<unsigned int>(size), base_dir);
  if (!ok) gltf_fail(path, tidy(err.empty() ? warn : err));
  bytes.clear();
  bytes.shrink_to_fit();
  check_model(model, path);
  Mesh out;
  if (model.materials.size() >= 65535)
    gltf_fail(path, fmt::format("{} materials, at most 65534", model.materials.size()));
  for (const auto& gm : model.materials) out.materials.push_back(from_gltf(gm, path));
  if (!warn.empty()) out.warnings.push_back(fmt::format("{}: {}", gltf_label(path), tidy(warn)));
  std::vector<int> roots;
  if (!model.scenes.empty()) {
    const int s = model.defaultScene >= 0 ? model.defaultScene : 0;
    if (s >= static_cast<int>(model.scenes.size()))
      gltf_fail(path, fmt::format("default scene {} does not exist", s));
    roots = model.scenes[static_cast<std::size_t>(s)].nodes;
  } else {
    // No scene: every node that is nobody's child is a root.
    std::vector<bool> child(model.nodes.size(), false);
    for (const auto& n : model.nodes)
      for (int c : n.children)
        if (c >= 0 && c < static_cast<int>(child.size())) child[static_cast<std::size_t>(c)] = true;
    for (std::size_t i = 0; i < model.nodes.size(); ++i)
      if (!child[i]) roots.push_back(static_cast<int>(i));
  }
  GltfWalk walk;
  walk.on_path.assign(model.nodes.size(), 0);
  for (int r : roots) add_node(model, r, glm::dmat4(1.0), path, out, 0, walk);
  if (walk.skipped > kMaxItemWarnings)
    out.warnings.push_back(fmt::format("{}: {} more primitives skipped", gltf_label(path),
                                       walk.skipped - kMaxItemWarnings));
  if (out.triangles.empty())
    gltf_fail(path, fmt::format("no triangles ({} meshes, {} nodes, {} primitives in the scene, "
                                "{} of them skipped)",
                                model.meshes.size(), model.nodes.size(), walk.primitives,
                                walk.skipped));
  finish_mesh(out, gltf_label(path), walk.degenerate, walk.first_degenerate);
  return out;
}

Mesh load_mesh(const fs::path& path) {
  const std::string e = lower_ext(path);
  if (e == ".obj") return load_obj(path);
  if (e == ".gltf" || e == ".glb") return load_gltf(path);
  throw std::runtime_error(fmt::format(
      "mesh '{}': unknown extension '{}' (known: .obj, .gltf, .glb)", path.string(), e));
}

fs::path builtin_models_dir() { return fs::path(RTLM_SCENES_DATA_DIR) / "models"; }

fs::path find_asset(const std::string& name, const std::vector<fs::path>& search) {
  if (name.empty()) throw std::runtime_error("find_asset: empty asset name");
  const fs::path p(name);
  if (p.is_absolute()) {
    if (fs::exists(p)) return p;
    throw std::runtime_error(fmt::format("asset '{}': no such file", name));
  }
  std::string tried;
  for (const auto& dir : search) {
    const fs::path c = dir / p;
    if (fs::exists(c)) return c;
    tried += fmt::format("\n  {}", c.string());
  }
  if (search.empty()) tried = " (no search folders given: pass --assets DIR)";
  throw std::runtime_error(fmt::format("asset '{}' not found; looked in:{}", name, tried));
}

}  // namespace rtlm::scenes::mpbr
