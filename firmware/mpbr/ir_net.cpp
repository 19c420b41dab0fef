#include "firmware/mpbr/ir_net.hpp"

#include "tlm/input_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace rtlm::mpbr::ir {

namespace {

using nlohmann::json;
using scenes::Image;
using scenes::mpbr::BackgroundMaps;
using scenes::mpbr::CameraIntrinsics;

std::size_t sz(int v) { return static_cast<std::size_t>(v); }

[[noreturn]] void fail(const std::string& src, const std::string& field, const std::string& msg) {
  throw std::runtime_error(fmt::format("IR weights '{}': {}: {}", src, field, msg));
}

const char* type_name(const json& j) { return j.type_name(); }

const json& field(const std::string& src, const json& obj, const std::string& path, const char* key) {
  if (!obj.is_object()) fail(src, path, fmt::format("expected an object, got {}", type_name(obj)));
  auto it = obj.find(key);
  if (it == obj.end()) fail(src, path + "." + key, "missing");
  return *it;
}

long long get_int(const std::string& src, const json& obj, const std::string& path, const char* key, long long lo,
                  long long hi) {
  const json& v = field(src, obj, path, key);
  if (!v.is_number_integer()) fail(src, path + "." + key, fmt::format("expected an integer, got {}", type_name(v)));
  const long long x = v.get<long long>();
  if (x < lo || x > hi) fail(src, path + "." + key, fmt::format("{} outside {}..{}", x, lo, hi));
  return x;
}

float get_float(const std::string& src, const json& obj, const std::string& path, const char* key) {
  const json& v = field(src, obj, path, key);
  if (!v.is_number()) fail(src, path + "." + key, fmt::format("expected a number, got {}", type_name(v)));
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(src, path + "." + key, "not finite");
  return static_cast<float>(d);
}

std::string get_string(const std::string& src, const json& obj, const std::string& path, const char* key) {
  const json& v = field(src, obj, path, key);
  if (!v.is_string()) fail(src, path + "." + key, fmt::format("expected a string, got {}", type_name(v)));
  return v.get<std::string>();
}

template <class T>
std::vector<T> get_array(const std::string& src, const json& obj, const std::string& path, const char* key,
                         std::size_t expect, const char* what) {
  const json& v = field(src, obj, path, key);
  const std::string f = path + "." + key;
  if (!v.is_array()) fail(src, f, fmt::format("expected an array, got {}", type_name(v)));
  if (v.size() != expect) fail(src, f, fmt::format("expected {} entries ({}), got {}", expect, what, v.size()));
  std::vector<T> out;
  out.reserve(expect);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const json& e = v[i];
    if constexpr (std::is_floating_point_v<T>) {
      if (!e.is_number() || !std::isfinite(e.get<double>()))
        fail(src, fmt::format("{}[{}]", f, i), fmt::format("expected a finite number, got {}", e.dump()));
      out.push_back(static_cast<T>(e.get<double>()));
    } else {
      if (!e.is_number_integer()) fail(src, fmt::format("{}[{}]", f, i), fmt::format("expected an integer, got {}", e.dump()));
      const long long x = e.get<long long>();
      if (x < std::numeric_limits<T>::min() || x > std::numeric_limits<T>::max())
        fail(src, fmt::format("{}[{}]", f, i), fmt::format("{} does not fit the type", x));
      out.push_back(static_cast<T>(x));
    }
  }
  return out;
}

// RFC 4648 base64 (no line breaks; '=' padding).
std::vector<std::uint8_t> base64_decode(const std::string& src, const std::string& f, const std::string& s) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  if (s.size() % 4 != 0) fail(src, f, fmt::format("base64 length {} is not a multiple of 4", s.size()));
  std::vector<std::uint8_t> out;
  out.reserve(s.size() / 4 * 3);
  for (std::size_t i = 0; i < s.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int j = 0; j < 4; ++j) {
      const char c = s[i + sz(j)];
      if (c == '=' && i + 4 == s.size() && j >= 2) {
        v[j] = 0;
        ++pad;
      } else {
        if (pad) fail(src, f, fmt::format("base64 '=' inside the data at {}", i + sz(j)));
        v[j] = val(c);
        if (v[j] < 0) fail(src, f, fmt::format("character {} at {} is not base64", static_cast<int>(c), i + sz(j)));
      }
    }
    const std::uint32_t w = (std::uint32_t(v[0]) << 18) | (std::uint32_t(v[1]) << 12) | (std::uint32_t(v[2]) << 6) |
                            std::uint32_t(v[3]);
    out.push_back(static_cast<std::uint8_t>(w >> 16));
    if (pad < 2) out.push_back(static_cast<std::uint8_t>((w >> 8) & 0xff));
    if (pad < 1) out.push_back(static_cast<std::uint8_t>(w & 0xff));
  }
  return out;
}

ConvLayer parse_layer(const std::string& src, const json& j, const std::string& p) {
  ConvLayer L;
  L.name = get_string(src, j, p, "name");
  L.cin = static_cast<int>(get_int(src, j, p, "cin", 1, 4096));
  L.cout = static_cast<int>(get_int(src, j, p, "cout", 1, 4096));
  L.k = static_cast<int>(get_int(src, j, p, "k", 1, 7));
  L.stride = static_cast<int>(get_int(src, j, p, "stride", 1, 2));
  L.pad = static_cast<int>(get_int(src, j, p, "pad", 0, 6));
  const json& relu = field(src, j, p, "relu");
  if (!relu.is_boolean()) fail(src, p + ".relu", fmt::format("expected true or false, got {}", relu.dump()));
  L.relu = relu.get<bool>();
  L.in_scale = get_float(src, j, p, "in_scale");
  L.out_scale = get_float(src, j, p, "out_scale");
  const std::size_t co = sz(L.cout);
  L.bias = get_array<std::int32_t>(src, j, p, "bias_int32", co, "cout");
  L.mult = get_array<std::int32_t>(src, j, p, "mult", co, "cout");
  L.shift = get_array<int>(src, j, p, "shift", co, "cout");
  L.bias_f = get_array<float>(src, j, p, "bias_f32", co, "cout");
  const std::size_t nw = co * sz(L.cin) * sz(L.k) * sz(L.k);
  const auto wq = base64_decode(src, p + ".weights_int8", get_string(src, j, p, "weights_int8"));
  if (wq.size() != nw)
    fail(src, p + ".weights_int8", fmt::format("expected {} bytes (cout*cin*k*k), got {}", nw, wq.size()));
  L.weights.resize(nw);
  std::memcpy(L.weights.data(), wq.data(), nw);
  const auto wf = base64_decode(src, p + ".weights_f32", get_string(src, j, p, "weights_f32"));
  if (wf.size() != nw * 4)
    fail(src, p + ".weights_f32", fmt::format("expected {} bytes (4*cout*cin*k*k), got {}", nw * 4, wf.size()));
  L.weights_f.resize(nw);
  for (std::size_t i = 0; i < nw; ++i) {
    const std::uint32_t u = std::uint32_t(wf[4 * i]) | (std::uint32_t(wf[4 * i + 1]) << 8) |
                            (std::uint32_t(wf[4 * i + 2]) << 16) | (std::uint32_t(wf[4 * i + 3]) << 24);
    std::memcpy(&L.weights_f[i], &u, 4);
    if (!std::isfinite(L.weights_f[i])) fail(src, p + ".weights_f32", fmt::format("weight {} is not finite", i));
  }
  try {
    L.validate();
  } catch (const std::invalid_argument& e) {
    fail(src, p, e.what());
  }
  return L;
}

template <class T>
void check_tensor_size(const T& t, const char* what) {
  if (t.c <= 0 || t.h <= 0 || t.w <= 0 || t.data.size() != t.size())
    throw std::invalid_argument(fmt::format("IR {}: tensor {}x{}x{} holds {} values", what, t.c, t.h, t.w, t.data.size()));
}

}  // namespace

std::int64_t IrNet::macs(int h, int w) const {
  std::vector<std::pair<int, int>> size(net.nodes.size(), {h, w});
  std::int64_t total = 0;
  for (std::size_t i = 1; i < net.nodes.size(); ++i) {
    const Node& n = net.nodes[i];
    const auto [ih, iw] = size[sz(n.a)];
    switch (n.kind) {
      case Node::Kind::Conv: {
        const ConvLayer& L = net.layers[sz(n.layer)];
        total += L.macs(ih, iw);
        size[i] = {L.out_h(ih), L.out_w(iw)};
        break;
      }
      case Node::Kind::Upsample2x: size[i] = {2 * ih, 2 * iw}; break;
      default: size[i] = {ih, iw}; break;
    }
  }
  return total;
}

IrNet parse_ir_net(const std::string& text, const std::string& src) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    fail(src, "JSON", e.what());
  }
  if (get_string(src, doc, "$", "format") != "rtlm-mpbr-ir-net")
    fail(src, "$.format", fmt::format("expected \"rtlm-mpbr-ir-net\", got \"{}\"", get_string(src, doc, "$", "format")));
  const long long version = get_int(src, doc, "$", "version", 0, 1 << 30);
  if (version != 1) fail(src, "$.version", fmt::format("expected 1, got {}", version));
  IrNet r;
  r.source = src;
  const json& in = field(src, doc, "$", "input");
  get_int(src, in, "$.input", "channels", 3, 3);
  r.net.input_scale = get_float(src, in, "$.input", "scale");
  if (!(r.net.input_scale > 0)) fail(src, "$.input.scale", fmt::format("{} must be > 0", r.net.input_scale));
  const json& out = field(src, doc, "$", "output");
  get_int(src, out, "$.output", "channels", kOutputChannels, kOutputChannels);
  const auto off = get_array<float>(src, out, "$.output", "offset", kOutputChannels, "output channels");
  const auto gain = get_array<float>(src, out, "$.output", "gain", kOutputChannels, "output channels");
  for (int c = 0; c < kOutputChannels; ++c) {
    r.offset[sz(c)] = off[sz(c)];
    r.gain[sz(c)] = gain[sz(c)];
    if (!(gain[sz(c)] > 0)) fail(src, fmt::format("$.output.gain[{}]", c), fmt::format("{} must be > 0", gain[sz(c)]));
  }
  const json& layers = field(src, doc, "$", "layers");
  if (!layers.is_array() || layers.empty())
    fail(src, "$.layers", fmt::format("expected a non-empty array, got {}", layers.dump().substr(0, 40)));
  for (std::size_t i = 0; i < layers.size(); ++i) r.net.layers.push_back(parse_layer(src, layers[i], fmt::format("$.layers[{}]", i)));
  const json& nodes = field(src, doc, "$", "nodes");
  if (!nodes.is_array() || nodes.empty())
    fail(src, "$.nodes", fmt::format("expected a non-empty array, got {}", nodes.dump().substr(0, 40)));
  const long long nn = static_cast<long long>(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const std::string p = fmt::format("$.nodes[{}]", i);
    const json& j = nodes[i];
    Node n;
    n.name = get_string(src, j, p, "name");
    const std::string kind = get_string(src, j, p, "kind");
    if (kind == "input") {
      n.kind = Node::Kind::Input;
    } else if (kind == "conv") {
      n.kind = Node::Kind::Conv;
      n.layer = static_cast<int>(get_int(src, j, p, "layer", 0, static_cast<long long>(r.net.layers.size()) - 1));
    } else if (kind == "upsample2x") {
      n.kind = Node::Kind::Upsample2x;
    } else if (kind == "concat") {
      n.kind = Node::Kind::Concat;
      n.b = static_cast<int>(get_int(src, j, p, "b", 0, nn - 1));
    } else {
      fail(src, p + ".kind", fmt::format("expected input, conv, upsample2x or concat, got \"{}\"", kind));
    }
    if (n.kind != Node::Kind::Input) n.a = static_cast<int>(get_int(src, j, p, "a", 0, nn - 1));
    r.net.nodes.push_back(n);
  }
  r.net.output = static_cast<int>(get_int(src, doc, "$", "output_node", 1, nn - 1));
  try {
    r.net.validate();
  } catch (const std::invalid_argument& e) {
    fail(src, "graph", e.what());
  }
  // Output channels and the downsampling factor, propagated through the graph.
  std::vector<int> ch(r.net.nodes.size(), 3), down(r.net.nodes.size(), 1);
  for (std::size_t i = 1; i < r.net.nodes.size(); ++i) {
    const Node& n = r.net.nodes[i];
    switch (n.kind) {
      case Node::Kind::Conv: {
        const ConvLayer& L = r.net.layers[sz(n.layer)];
        ch[i] = L.cout;
        down[i] = down[sz(n.a)] * L.stride;
        if (L.pad != L.k / 2)
          fail(src, fmt::format("graph: layer '{}'", L.name),
               fmt::format("pad {} with k {}: only 'same' padding (k / 2) keeps sizes that concatenate", L.pad, L.k));
        break;
      }
      case Node::Kind::Upsample2x: ch[i] = ch[sz(n.a)]; down[i] = down[sz(n.a)]; break;
      case Node::Kind::Concat:
        ch[i] = ch[sz(n.a)] + ch[sz(n.b)];
        down[i] = std::max(down[sz(n.a)], down[sz(n.b)]);
        break;
      case Node::Kind::Input: break;
    }
    r.downsample = std::max(r.downsample, down[i]);
  }
  if (ch[sz(r.net.output)] != kOutputChannels)
    fail(src, "$.output_node", fmt::format("node {} has {} channels, expected {}", r.net.output, ch[sz(r.net.output)],
                                           kOutputChannels));
  return r;
}

IrNet load_ir_net(const std::filesystem::path& file) {
  // A regular file under 256 MB (the committed weights are well under 1 MB), checked before it
  // is opened: a FIFO would block, a huge file would be read whole.
  return parse_ir_net(tlm::read_text_file(file, "IR weights", std::uint64_t{256} << 20), file.string());
}

FTensor image_tensor(const Image& im) {
  if (im.empty() || im.rgb.size() != im.pixels() * 3)
    throw std::invalid_argument(fmt::format("IR input image {}x{} holds {} values", im.width, im.height, im.rgb.size()));
  FTensor t{3, im.height, im.width, {}};
  t.data.resize(t.size());
  const std::size_t px = im.pixels();
  for (std::size_t i = 0; i < px; ++i)
    for (std::size_t c = 0; c < 3; ++c) t.data[c * px + i] = im.rgb[3 * i + c];
  return t;
}

QTensor quantise_input(const Image& im, float scale) {
  if (!(scale > 0)) throw std::invalid_argument(fmt::format("IR input scale {} must be > 0", scale));
  const FTensor f = image_tensor(im);
  QTensor q{f.c, f.h, f.w, scale, {}};
  q.data.resize(f.size());
  for (std::size_t i = 0; i < f.data.size(); ++i) {
    const float v = f.data[i];
    if (!std::isfinite(v)) throw std::invalid_argument(fmt::format("IR input image: value {} is not finite", i));
    // floor(v / scale + 0.5) in float (scripts/train_ir_net.py quantises the same way).
    const float r = std::floor(v / scale + 0.5f);
    q.data[i] = static_cast<std::int8_t>(std::clamp(r, 0.0f, 127.0f));
  }
  return q;
}

FTensor dequantise(const QTensor& q) {
  FTensor f{q.c, q.h, q.w, {}};
  f.data.resize(q.data.size());
  for (std::size_t i = 0; i < q.data.size(); ++i) f.data[i] = q.scale * static_cast<float>(q.data[i]);
  return f;
}

FTensor conv_fp32(const ConvLayer& L, const FTensor& in) {
  check_tensor_size(in, "conv_fp32 input");
  if (in.c != L.cin)
    throw std::invalid_argument(fmt::format("IR layer '{}': input has {} channels, layer takes {}", L.name, in.c, L.cin));
  const std::size_t nw = sz(L.cout) * sz(L.cin) * sz(L.k) * sz(L.k);
  if (L.weights_f.size() != nw || L.bias_f.size() != sz(L.cout))
    throw std::invalid_argument(fmt::format("IR layer '{}': FP32 form has {} weights and {} biases, expected {} and {}",
                                            L.name, L.weights_f.size(), L.bias_f.size(), nw, L.cout));
  FTensor out{L.cout, L.out_h(in.h), L.out_w(in.w), {}};
  if (out.h <= 0 || out.w <= 0)
    throw std::invalid_argument(fmt::format("IR layer '{}': input {}x{} is too small", L.name, in.h, in.w));
  out.data.assign(out.size(), 0.0f);
  const int k = L.k;
  const std::size_t opx = sz(out.h) * sz(out.w);
  // Accumulate channel by channel into the output plane (fixed order: deterministic).
  for (int co = 0; co < L.cout; ++co) {
    float* o = out.data.data() + sz(co) * opx;
    std::fill(o, o + opx, L.bias_f[sz(co)]);
    for (int ci = 0; ci < L.cin; ++ci) {
      const float* plane = in.data.data() + sz(ci) * sz(in.h) * sz(in.w);
      const float* w = L.weights_f.data() + (sz(co) * sz(L.cin) + sz(ci)) * sz(k) * sz(k);
      for (int ky = 0; ky < k; ++ky)
        for (int kx = 0; kx < k; ++kx) {
          const float wv = w[ky * k + kx];
          for (int oy = 0; oy < out.h; ++oy) {
            const int iy = oy * L.stride - L.pad + ky;
            if (iy < 0 || iy >= in.h) continue;
            const float* row = plane + sz(iy) * sz(in.w);
            float* orow = o + sz(oy) * sz(out.w);
            for (int ox = 0; ox < out.w; ++ox) {
              const int ix = ox * L.stride - L.pad + kx;
              if (ix < 0 || ix >= in.w) continue;
              orow[ox] += wv * row[ix];
            }
          }
        }
    }
    if (L.relu)
      for (std::size_t i = 0; i < opx; ++i) o[i] = std::max(o[i], 0.0f);
  }
  return out;
}

FTensor run_fp32(const Network& net, const FTensor& input) {
  net.validate();
  check_tensor_size(input, "run_fp32 input");
  if (input.c != 3) throw std::invalid_argument(fmt::format("IR network: input has {} channels, expected 3", input.c));
  std::vector<FTensor> t;
  t.reserve(net.nodes.size());
  t.push_back(input);
  for (std::size_t i = 1; i < net.nodes.size(); ++i) {
    const Node& n = net.nodes[i];
    switch (n.kind) {
      case Node::Kind::Conv: t.push_back(conv_fp32(net.layers[sz(n.layer)], t[sz(n.a)])); break;
      case Node::Kind::Upsample2x: {
        const FTensor& a = t[sz(n.a)];
        FTensor o{a.c, 2 * a.h, 2 * a.w, {}};
        o.data.resize(o.size());
        for (int c = 0; c < o.c; ++c)
          for (int y = 0; y < o.h; ++y)
            for (int x = 0; x < o.w; ++x)
              o.data[(sz(c) * sz(o.h) + sz(y)) * sz(o.w) + sz(x)] =
                  a.data[(sz(c) * sz(a.h) + sz(y / 2)) * sz(a.w) + sz(x / 2)];
        t.push_back(std::move(o));
        break;
      }
      case Node::Kind::Concat: {
        const FTensor &a = t[sz(n.a)], &b = t[sz(n.b)];
        if (a.h != b.h || a.w != b.w)
          throw std::invalid_argument(fmt::format("IR concat '{}': sizes differ ({}x{} and {}x{})", n.name, a.h, a.w, b.h, b.w));
        FTensor o{a.c + b.c, a.h, a.w, a.data};
        o.data.insert(o.data.end(), b.data.begin(), b.data.end());
        t.push_back(std::move(o));
        break;
      }
      case Node::Kind::Input: t.emplace_back(); break;
    }
  }
  return t[sz(net.output)];
}

BackgroundMaps decode_maps(const IrNet& net, const FTensor& out, const CameraIntrinsics& camera) {
  check_tensor_size(out, "decode_maps");
  if (out.c != kOutputChannels)
    throw std::invalid_argument(fmt::format("IR decode: output has {} channels, expected {}", out.c, kOutputChannels));
  BackgroundMaps m;
  m.width = out.w;
  m.height = out.h;
  m.camera = camera;
  m.albedo = Image(out.w, out.h);
  m.normal = Image(out.w, out.h);
  m.lighting = Image(out.w, out.h);
  m.depth.assign(m.pixels(), 0.0f);
  const std::size_t px = m.pixels();
  auto v = [&](int c, std::size_t i) {
    return net.offset[sz(c)] + net.gain[sz(c)] * out.data[sz(c) * px + i];
  };
  for (std::size_t i = 0; i < px; ++i) {
    double n[3];
    for (int c = 0; c < 3; ++c) {
      m.albedo.rgb[3 * i + sz(c)] = std::clamp(v(c, i), 0.0f, 1.0f);
      m.lighting.rgb[3 * i + sz(c)] = std::exp(std::min(v(7 + c, i), 80.0f));
      n[c] = v(3 + c, i);
    }
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int c = 0; c < 3; ++c)
      m.normal.rgb[3 * i + sz(c)] = len > 1e-6 ? static_cast<float>(n[c] / len) : (c == 2 ? 1.0f : 0.0f);
    m.depth[i] = std::exp(std::clamp(v(6, i), -80.0f, 80.0f));
  }
  return m;
}

namespace {
void check_input_size(const IrNet& net, const Image& im) {
  if (im.empty() || im.width % net.downsample != 0 || im.height % net.downsample != 0)
    throw std::invalid_argument(fmt::format("IR network '{}': image {}x{} must be a non-empty multiple of {} both ways",
                                            net.source, im.width, im.height, net.downsample));
}
}  // namespace

BackgroundMaps infer_fp32(const IrNet& net, const Image& camera, const CameraIntrinsics& intrinsics) {
  check_input_size(net, camera);
  return decode_maps(net, run_fp32(net.net, image_tensor(camera)), intrinsics);
}

BackgroundMaps infer_int8(const IrNet& net, const Image& camera, const CameraIntrinsics& intrinsics) {
  check_input_size(net, camera);
  return decode_maps(net, dequantise(run_int8(net.net, quantise_input(camera, net.net.input_scale))), intrinsics);
}

MapErrors map_errors(const BackgroundMaps& p, const BackgroundMaps& r) {
  if (p.width != r.width || p.height != r.height)
    throw std::invalid_argument(
        fmt::format("IR map errors: sizes differ ({}x{} and {}x{})", p.width, p.height, r.width, r.height));
  p.validate();
  r.validate();
  auto log_err = [](const std::vector<float>& a, const std::vector<float>& b, bool normal) {
    double num = 0, den = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      double x = a[i], y = b[i];
      if (normal) {
        x = 0.5 * x + 0.5;
        y = 0.5 * y + 0.5;
      }
      const double lx = std::log1p(std::max(x, 0.0)), ly = std::log1p(std::max(y, 0.0));
      num += (lx - ly) * (lx - ly);
      den += ly * ly;
    }
    return den > 0 ? 100.0 * std::sqrt(num / den) : 0.0;
  };
  MapErrors e;
  e.albedo = log_err(p.albedo.rgb, r.albedo.rgb, false);
  e.normal = log_err(p.normal.rgb, r.normal.rgb, true);
  e.depth = log_err(p.depth, r.depth, false);
  e.lighting = log_err(p.lighting.rgb, r.lighting.rgb, false);
  const std::size_t px = p.pixels();
  double sa = 0, ang = 0, rel = 0, sl = 0;
  for (std::size_t i = 0; i < px; ++i) {
    double dot = 0;
    for (std::size_t c = 0; c < 3; ++c) {
      const double da = double{p.albedo.rgb[3 * i + c]} - r.albedo.rgb[3 * i + c];
      sa += da * da;
      const double dl = std::log(std::max(double{p.lighting.rgb[3 * i + c]}, 1e-30)) -
                        std::log(std::max(double{r.lighting.rgb[3 * i + c]}, 1e-30));
      sl += dl * dl;
      dot += double{p.normal.rgb[3 * i + c]} * r.normal.rgb[3 * i + c];
    }
    ang += std::acos(std::clamp(dot, -1.0, 1.0));
    rel += std::abs(double{p.depth[i]} - r.depth[i]) / r.depth[i];
  }
  const double n = static_cast<double>(px);
  e.albedo_rmse = std::sqrt(sa / (3 * n));
  e.normal_angle_deg = ang / n * 180.0 / 3.14159265358979323846;
  e.depth_abs_rel = rel / n;
  e.lighting_log_rmse = std::sqrt(sl / (3 * n));
  return e;
}

}  // namespace rtlm::mpbr::ir
