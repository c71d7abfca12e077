// The product codecs the framework knows itself (metrics, time series, image lists), in
// plain text with every double written to 17 significant digits, so that a restored
// product is the saved one bit for bit; and the registry's lookup.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "powderbed/module.hpp"
#include "powderbed/output_file.hpp"
#include "resume_records.hpp"

namespace powderbed {
namespace {

namespace fs = std::filesystem;

using resume_detail::exactNumber;
using resume_detail::splitTabs;

double parseNumber(const std::string& s, const fs::path& p) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0')
    throw std::runtime_error(p.string() + ": '" + s + "' is not a number");
  return v;
}

std::vector<std::string> readLines(const fs::path& p, const char* magic) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error(p.string() + ": cannot open");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);)
    lines.push_back(l);
  if (lines.empty() || lines.front() != magic)
    throw std::runtime_error(p.string() + ": not a saved " + std::string(magic + 2) + " file");
  if (lines.back() != "# end") throw std::runtime_error(p.string() + ": truncated (no end line)");
  lines.pop_back();
  lines.erase(lines.begin());
  return lines;
}

ProductCodec metricsCodec() {
  ProductCodec c;
  c.extension = ".txt";
  c.save = [](const Product& p, const MaterialTable&, const fs::path& path) {
    const auto& m = dynamic_cast<const MetricsProduct&>(p);
    std::string t = "# metrics\n";
    for (const auto& x : m.metrics)
      t += x.name + "\t" + x.unit + "\t" + exactNumber(x.value) + "\n";
    writeFileAtomically(path, t + "# end\n");
  };
  c.load = [](const fs::path& path, MaterialTable&) -> std::shared_ptr<const Product> {
    auto m = std::make_shared<MetricsProduct>();
    for (const auto& l : readLines(path, "# metrics")) {
      const auto f = splitTabs(l);
      if (f.size() != 3)
        throw std::runtime_error(path.string() + ": a line is not name, unit, value");
      m->metrics.push_back({f[0], parseNumber(f[2], path), f[1]});
    }
    return m;
  };
  return c;
}

ProductCodec seriesCodec() {
  ProductCodec c;
  c.extension = ".txt";
  c.save = [](const Product& p, const MaterialTable&, const fs::path& path) {
    const auto& s = dynamic_cast<const TimeSeriesProduct&>(p);
    std::string t = "# timeseries\n";
    for (std::size_t k = 0; k < s.names.size(); ++k)
      t += (k ? "\t" : "") + s.names[k];
    t += "\n";
    for (std::size_t k = 0; k < s.units.size(); ++k)
      t += (k ? "\t" : "") + s.units[k];
    t += "\n";
    const std::size_t rows = s.columns.empty() ? 0 : s.columns.front().size();
    for (std::size_t r = 0; r < rows; ++r) {
      for (std::size_t k = 0; k < s.columns.size(); ++k)
        t += (k ? "\t" : "") + exactNumber(s.columns[k].at(r));
      t += "\n";
    }
    writeFileAtomically(path, t + "# end\n");
  };
  c.load = [](const fs::path& path, MaterialTable&) -> std::shared_ptr<const Product> {
    const auto lines = readLines(path, "# timeseries");
    if (lines.size() < 2) throw std::runtime_error(path.string() + ": no names and units");
    auto s = std::make_shared<TimeSeriesProduct>();
    if (!lines[0].empty()) s->names = splitTabs(lines[0]);
    if (!lines[1].empty()) s->units = splitTabs(lines[1]);
    s->columns.assign(s->names.size(), {});
    for (std::size_t r = 2; r < lines.size(); ++r) {
      const auto f = splitTabs(lines[r]);
      if (f.size() != s->names.size())
        throw std::runtime_error(path.string() + ": row " + std::to_string(r - 1) +
                                 " has the wrong number of values");
      for (std::size_t k = 0; k < f.size(); ++k)
        s->columns[k].push_back(parseNumber(f[k], path));
    }
    return s;
  };
  return c;
}

ProductCodec imagesCodec() {
  ProductCodec c;
  c.extension = ".txt";
  c.save = [](const Product& p, const MaterialTable&, const fs::path& path) {
    std::string t = "# images\n";
    for (const auto& f : dynamic_cast<const ImagesProduct&>(p).files)
      t += f + "\n";
    writeFileAtomically(path, t + "# end\n");
  };
  c.load = [](const fs::path& path, MaterialTable&) -> std::shared_ptr<const Product> {
    auto m = std::make_shared<ImagesProduct>();
    m->files = readLines(path, "# images");
    return m;
  };
  return c;
}

}  // namespace

const ProductCodec* ModuleRegistry::productCodec(const std::string& type) const {
  auto it = codecs_.find(type);
  if (it != codecs_.end()) return &it->second;
  static const std::map<std::string, ProductCodec> builtin = {
      {product::kMetrics, metricsCodec()},
      {product::kTimeSeries, seriesCodec()},
      {product::kImages, imagesCodec()},
  };
  auto b = builtin.find(type);
  return b == builtin.end() ? nullptr : &b->second;
}

}  // namespace powderbed
