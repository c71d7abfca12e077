// The particle list as glTF 2.0 binary (a .glb): a shared unit icosphere, a node per
// sphere. The format: https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "export/export.hpp"
#include "powderbed/output_file.hpp"

namespace powderbed::exporter {

namespace {

struct Icosphere {
  std::vector<std::array<float, 3>> v;  // unit vectors: positions and normals alike
  std::vector<std::uint16_t> tri;
};

// The icosahedron with each triangle cut in four: 42 vertices, 80 triangles.
Icosphere icosphere() {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<std::array<double, 3>> p = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                          {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                          {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  const int faces[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                            {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                            {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                            {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  std::map<std::pair<int, int>, int> mid;
  auto middle = [&](int a, int b) {
    const auto key = std::make_pair(std::min(a, b), std::max(a, b));
    const auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    p.push_back({0.5 * (p[a][0] + p[b][0]), 0.5 * (p[a][1] + p[b][1]), 0.5 * (p[a][2] + p[b][2])});
    return mid[key] = static_cast<int>(p.size() - 1);
  };
  Icosphere s;
  for (const auto& f : faces) {
    const int a = middle(f[0], f[1]), b = middle(f[1], f[2]), c = middle(f[2], f[0]);
    for (int q : {f[0], a, c, f[1], b, a, f[2], c, b, a, b, c})
      s.tri.push_back(static_cast<std::uint16_t>(q));
  }
  for (const auto& q : p) {
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    s.v.push_back(
        {static_cast<float>(q[0] / n), static_cast<float>(q[1] / n), static_cast<float>(q[2] / n)});
  }
  return s;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

void put32(std::string& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k)
    out.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}

}  // namespace

void writeGltf(const std::vector<ListSphere>& s, const std::string& path) {
  const Icosphere ico = icosphere();
  std::string bin;
  for (const auto& q : ico.v)
    for (float c : q) {
      char b[4];
      std::memcpy(b, &c, 4);  // x86-64: little-endian, as glTF wants
      bin.append(b, 4);
    }
  const std::size_t vbytes = bin.size();
  for (std::uint16_t i : ico.tri) {
    bin.push_back(static_cast<char>(i & 0xff));
    bin.push_back(static_cast<char>(i >> 8));
  }
  const std::size_t ibytes = bin.size() - vbytes;
  while (bin.size() % 4)
    bin.push_back('\0');

  std::string j = "{\"asset\":{\"version\":\"2.0\",\"generator\":\"powderbed\"},";
  j += "\"buffers\":[{\"byteLength\":" + std::to_string(bin.size()) + "}],";
  j += "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":" + std::to_string(vbytes) +
       ",\"byteStride\":12,\"target\":34962},{\"buffer\":0,\"byteOffset\":" +
       std::to_string(vbytes) + ",\"byteLength\":" + std::to_string(ibytes) +
       ",\"target\":34963}],";
  // Positions and normals are the same unit vectors: one view, two accessors.
  j += "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":" +
       std::to_string(ico.v.size()) +
       ",\"type\":\"VEC3\",\"min\":[-1,-1,-1],\"max\":[1,1,1]},{\"bufferView\":0,"
       "\"componentType\":5126,\"count\":" +
       std::to_string(ico.v.size()) +
       ",\"type\":\"VEC3\"},{\"bufferView\":1,\"componentType\":5123,\"count\":" +
       std::to_string(ico.tri.size()) + ",\"type\":\"SCALAR\"}],";
  const char* names[3] = {"sphere", "clump_member", "fibre"};
  const char* colours[3] = {"[0.85,0.55,0.25,1]", "[0.30,0.55,0.85,1]", "[0.20,0.70,0.30,1]"};
  j += "\"materials\":[";
  for (int k = 0; k < 3; ++k)
    j += std::string(k ? "," : "") + "{\"name\":\"" + names[k] +
         "\",\"pbrMetallicRoughness\":{\"baseColorFactor\":" + colours[k] +
         ",\"metallicFactor\":0,\"roughnessFactor\":0.8}}";
  j += "],\"meshes\":[";
  for (int k = 0; k < 3; ++k)
    j += std::string(k ? "," : "") + "{\"name\":\"" + names[k] +
         "\",\"primitives\":[{\"attributes\":{\"POSITION\":0,\"NORMAL\":1},\"indices\":2,"
         "\"material\":" +
         std::to_string(k) + "}]}";
  j += "],\"nodes\":[{\"name\":\"bed\",\"children\":[";
  for (std::size_t i = 0; i < s.size(); ++i)
    j += (i ? "," : "") + std::to_string(i + 1);
  j += "]}";
  for (const auto& q : s) {
    const int kind = q.kind >= 0 && q.kind <= 2 ? q.kind : 0;
    j += ",{\"mesh\":" + std::to_string(kind) + ",\"translation\":[" + num(q.p[0]) + "," +
         num(q.p[1]) + "," + num(q.p[2]) + "],\"scale\":[" + num(q.r) + "," + num(q.r) + "," +
         num(q.r) + "]}";
  }
  j += "],\"scenes\":[{\"nodes\":[0]}],\"scene\":0}";
  while (j.size() % 4)
    j.push_back(' ');

  std::string out = "glTF";
  put32(out, 2);
  put32(out, static_cast<std::uint32_t>(12 + 8 + j.size() + 8 + bin.size()));
  put32(out, static_cast<std::uint32_t>(j.size()));
  out += "JSON";
  out += j;
  put32(out, static_cast<std::uint32_t>(bin.size()));
  out.append("BIN\0", 4);
  out += bin;
  writeFileAtomically(path, out);
}

}  // namespace powderbed::exporter
