#include "particle_io/particle_file.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "powderbed/expression.hpp"

namespace powderbed {
namespace {

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a])))
    ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1])))
    --b;
  return s.substr(a, b - a);
}

std::string lower(std::string s) {
  for (auto& c : s)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

struct Where {
  std::string file;
  int line = 0;
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(file + ":" + std::to_string(line) + ": " + what);
  }
};

double number(const std::string& cell, const Where& w, const std::string& column) {
  const std::string t = trim(cell);
  if (t.empty()) w.fail("column '" + column + "' is empty");
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(t, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != t.size() || !std::isfinite(v))
    w.fail("column '" + column + "': '" + t + "' is not a number");
  return v;
}

// A row's checks, the same for every format.
void check(const ParticleRow& r, const Where& w) {
  if (!(r.r > 0)) w.fail("radius " + std::to_string(r.r) + " m is not positive");
}

ParticleFile readXyz(std::ifstream& in, const Where& base, double scale) {
  ParticleFile out;
  out.format = ParticleFormat::kXyz;
  Where w = base;
  for (std::string line; std::getline(in, line);) {
    ++w.line;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    std::istringstream ss(t);
    std::vector<std::string> cells;
    for (std::string c; ss >> c;)
      cells.push_back(c);
    if (cells.size() != 4)
      w.fail("expected 4 columns x y z r, found " + std::to_string(cells.size()));
    ParticleRow r;
    for (std::size_t k = 0; k < 3; ++k)
      r.p[k] = scale * number(cells[k], w, std::string(1, "xyz"[k]));
    r.r = scale * number(cells[3], w, "r");
    r.line = w.line;
    check(r, w);
    out.rows.push_back(r);
  }
  return out;
}

ParticleFile readCsv(std::ifstream& in, const Where& base, double scale) {
  ParticleFile out;
  out.format = ParticleFormat::kCsv;
  Where w = base;
  std::vector<std::string> names;
  std::vector<double> factor;
  std::map<std::string, std::size_t> col;
  for (std::string line; std::getline(in, line);) {
    ++w.line;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    std::vector<std::string> cells;  // an empty last field counts ("1,2,")
    for (std::size_t from = 0;;) {
      const std::size_t comma = t.find(',', from);
      cells.push_back(
          trim(t.substr(from, comma == std::string::npos ? std::string::npos : comma - from)));
      if (comma == std::string::npos) break;
      from = comma + 1;
    }
    if (names.empty()) {
      // The header: names with optional units in brackets.
      for (const auto& c : cells) {
        std::string name = c, unit;
        const auto open = c.find('['), close = c.find(']');
        if (open != std::string::npos) {
          if (close == std::string::npos || close < open)
            w.fail("unclosed '[' in column '" + c + "'");
          name = trim(c.substr(0, open));
          unit = trim(c.substr(open + 1, close - open - 1));
        }
        name = lower(name);
        if (name == "radius") name = "r";
        if (name == "diameter") name = "d";
        double f = 1.0;
        const bool length = name == "x" || name == "y" || name == "z" || name == "r" || name == "d";
        if (!unit.empty()) {
          // A unit expression ("um", "mm/s"): the value of "1 <unit>" in SI.
          try {
            f = evaluateExpression("1 " + unit).value;
          } catch (const std::exception&) {
            w.fail("column '" + c + "': unknown unit '" + unit + "'");
          }
        } else if (length) {
          f = scale;
        }
        if (col.count(name)) w.fail("column '" + name + "' appears twice");
        col[name] = names.size();
        names.push_back(name);
        factor.push_back(f);
      }
      for (const char* need : {"x", "y", "z"})
        if (!col.count(need)) w.fail(std::string("the header has no column '") + need + "'");
      if (!col.count("r") && !col.count("d")) w.fail("the header has no column 'r' (or 'd')");
      continue;
    }
    if (cells.size() != names.size())
      w.fail("expected " + std::to_string(names.size()) + " columns as the header, found " +
             std::to_string(cells.size()));
    ParticleRow r;
    auto get = [&](const std::string& name) {
      const std::size_t k = col.at(name);
      return factor[k] * number(cells[k], w, name);
    };
    r.p = {get("x"), get("y"), get("z")};
    r.r = col.count("r") ? get("r") : 0.5 * get("d");
    if (col.count("vx")) r.v[0] = get("vx");
    if (col.count("vy")) r.v[1] = get("vy");
    if (col.count("vz")) r.v[2] = get("vz");
    if (col.count("id"))
      r.id = static_cast<std::int64_t>(std::llround(number(cells[col["id"]], w, "id")));
    if (col.count("type"))
      r.type = static_cast<int>(std::lround(number(cells[col["type"]], w, "type")));
    if (col.count("material")) r.material = cells[col["material"]];
    r.line = w.line;
    check(r, w);
    out.rows.push_back(r);
  }
  if (names.empty()) w.fail("no header line (x, y, z, r with units in brackets)");
  return out;
}

// The last frame of a LIGGGHTS dump custom file.
ParticleFile readLiggghts(std::ifstream& in, const Where& base, double scale) {
  ParticleFile out;
  out.format = ParticleFormat::kLiggghts;
  Where w = base;
  std::vector<ParticleRow> frame;
  std::map<std::string, std::size_t> col;
  long long expected = -1;
  bool atoms = false, frames = false;
  std::string line;
  auto finish = [&]() {
    if (atoms && expected >= 0 && static_cast<long long>(frame.size()) != expected)
      w.fail("the frame has " + std::to_string(frame.size()) + " atoms, its header says " +
             std::to_string(expected));
    if (atoms) out.rows = frame, frames = true;
  };
  while (std::getline(in, line)) {
    ++w.line;
    const std::string t = trim(line);
    if (t.empty()) continue;
    if (t.rfind("ITEM:", 0) == 0) {
      const std::string item = trim(t.substr(5));
      if (item.rfind("TIMESTEP", 0) == 0) {
        finish();
        atoms = false, frame.clear(), expected = -1;
      } else if (item.rfind("NUMBER OF ATOMS", 0) == 0) {
        if (!std::getline(in, line)) w.fail("the file ends after NUMBER OF ATOMS");
        ++w.line;
        expected = static_cast<long long>(number(line, w, "NUMBER OF ATOMS"));
      } else if (item.rfind("ATOMS", 0) == 0) {
        col.clear();
        std::istringstream ss(item.substr(5));
        std::size_t k = 0;
        for (std::string c; ss >> c; ++k)
          col[c] = k;
        for (const char* need : {"x", "y", "z", "radius"})
          if (!col.count(need))
            w.fail(std::string("ITEM: ATOMS has no column '") + need +
                   "' (dump custom with x y z radius)");
        atoms = true;
      }
      continue;
    }
    if (!atoms) continue;  // timestep, box bounds
    std::istringstream ss(t);
    std::vector<std::string> cells;
    for (std::string c; ss >> c;)
      cells.push_back(c);
    if (cells.size() < col.size())
      w.fail("expected " + std::to_string(col.size()) + " columns, found " +
             std::to_string(cells.size()));
    auto get = [&](const char* name) { return number(cells[col.at(name)], w, name); };
    ParticleRow r;
    r.p = {scale * get("x"), scale * get("y"), scale * get("z")};
    r.r = scale * get("radius");
    if (col.count("vx"))
      r.v = {get("vx"), col.count("vy") ? get("vy") : 0.0, col.count("vz") ? get("vz") : 0.0};
    if (col.count("id")) r.id = static_cast<std::int64_t>(std::llround(get("id")));
    if (col.count("type")) r.type = static_cast<int>(std::lround(get("type")));
    r.line = w.line;
    check(r, w);
    frame.push_back(r);
  }
  finish();
  if (!frames) w.fail("no ITEM: ATOMS section (is it a LIGGGHTS dump custom file?)");
  return out;
}

}  // namespace

const char* formatName(ParticleFormat f) {
  switch (f) {
    case ParticleFormat::kCsv:
      return "csv";
    case ParticleFormat::kLiggghts:
      return "liggghts";
    case ParticleFormat::kXyz:
      return "xyz";
    case ParticleFormat::kAuto:
      break;
  }
  return "auto";
}

ParticleFile readParticleFile(const std::filesystem::path& file, ParticleFormat format,
                              double scale) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot be read");
  if (format == ParticleFormat::kAuto) {
    // By content: a dump starts with ITEM:, a CSV has commas in its first data line.
    std::string line;
    while (std::getline(in, line)) {
      const std::string t = trim(line);
      if (t.empty() || t[0] == '#') continue;
      format = t.rfind("ITEM:", 0) == 0           ? ParticleFormat::kLiggghts
               : t.find(',') != std::string::npos ? ParticleFormat::kCsv
                                                  : ParticleFormat::kXyz;
      break;
    }
    if (format == ParticleFormat::kAuto)
      throw std::runtime_error(file.string() + ": holds no particles");
    in.clear();
    in.seekg(0);
  }
  const Where w{file.string(), 0};
  switch (format) {
    case ParticleFormat::kCsv:
      return readCsv(in, w, scale);
    case ParticleFormat::kLiggghts:
      return readLiggghts(in, w, scale);
    default:
      return readXyz(in, w, scale);
  }
}

}  // namespace powderbed
