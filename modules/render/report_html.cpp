#include "report_html.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <openvdb/version.h>
#include <vtkBase64Utilities.h>
#include <vtkVersion.h>

#ifndef POWDERBED_VERSION
#define POWDERBED_VERSION "unknown"
#endif

namespace powderbed::render::html_parts {

namespace fs = std::filesystem;

std::string readAll(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string html(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

// RFC 4648 base64. VTK's mark_end must stay off: it appends "====" to input whose size
// is a multiple of 3, which browsers refuse (a third of a report's images were broken).
std::string base64(const std::string& in) {
  std::string out(in.size() / 3 * 4 + 8, '\0');
  const unsigned long n = vtkBase64Utilities::Encode(
      reinterpret_cast<const unsigned char*>(in.data()), static_cast<unsigned long>(in.size()),
      reinterpret_cast<unsigned char*>(&out[0]), 0);
  out.resize(n);
  return out;
}

const char* const kStyle =
    "<style>body{font-family:sans-serif;margin:2em;max-width:1400px}"
    "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;"
    "text-align:left}th{background:#eee}figure{display:inline-block;margin:0.5em;"
    "vertical-align:top}img{max-width:680px;border:1px solid #ddd}figcaption{font-size:90%}"
    "pre{background:#f6f6f6;padding:1em;overflow:auto;max-height:40em}</style>";

std::string versions() {
  std::ostringstream o;
  o << "<table><tr><th>component</th><th>version</th></tr>"
    << "<tr><td>powderbed</td><td>" << POWDERBED_VERSION << "</td></tr>"
    << "<tr><td>VTK</td><td>" << vtkVersion::GetVTKVersion() << "</td></tr>"
    << "<tr><td>OpenVDB</td><td>" << OPENVDB_LIBRARY_MAJOR_VERSION_NUMBER << "."
    << OPENVDB_LIBRARY_MINOR_VERSION_NUMBER << "." << OPENVDB_LIBRARY_PATCH_VERSION_NUMBER
    << "</td></tr><tr><td>compiler</td><td>" << html(__VERSION__) << "</td></tr></table>";
  return o.str();
}

std::vector<fs::path> filesUnder(const fs::path& dir, const std::string& suffix,
                                 const std::set<fs::path>& skip) {
  std::vector<fs::path> out;
  if (!fs::exists(dir)) return out;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator();
       ++it) {
    if (it->is_directory() && skip.count(it->path())) {
      it.disable_recursion_pending();
      continue;
    }
    const std::string name = it->path().generic_string();
    if (it->is_regular_file() && name.size() >= suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      out.push_back(it->path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string figure(const fs::path& png, const fs::path& base) {
  const std::string rel = fs::relative(png, base).generic_string();
  return "<figure><a href=\"" + html(rel) + "\"><img alt=\"" + html(rel) +
         "\" src=\"data:image/png;base64," + base64(readAll(png)) + "\"></a><figcaption>" +
         html(rel) + "</figcaption></figure>\n";
}

std::string link(const fs::path& file, const fs::path& base, const std::string& text) {
  if (!fs::exists(file)) return "";
  return "<a href=\"" + html(fs::relative(file, base).generic_string()) + "\">" + html(text) +
         "</a> ";
}

std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool q = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (q) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur += '"';
        ++i;
      } else if (c == '"') {
        q = false;
      } else {
        cur += c;
      }
    } else if (c == '"') {
      q = true;
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

bool leadingNumber(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end != s.c_str();
}

std::string safeFileName(std::string s) {
  for (auto& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '.' && ch != '_' && ch != '-')
      ch = '_';
  return s;
}

std::string csvNumber(double v) {
  if (std::isnan(v)) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

}  // namespace powderbed::render::html_parts
