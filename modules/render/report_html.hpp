// The pieces the HTML reports (report.cpp, calibration_report.cpp) are made of.
#pragma once

#include <filesystem>
#include <set>
#include <string>
#include <vector>

namespace powderbed::render::html_parts {

std::string readAll(const std::filesystem::path& p);
/// Escapes <, >, & and " for HTML text and attributes.
std::string html(const std::string& s);
/// RFC 4648 base64 (at most two padding characters).
std::string base64(const std::string& in);
/// The page style.
extern const char* const kStyle;
/// The versions table (powderbed, VTK, OpenVDB, compiler).
std::string versions();
/// Files under `dir` whose path ends with `suffix` (".png", or "/bed_3d.f32" for that
/// name), not inside a folder of `skip`, sorted by path.
std::vector<std::filesystem::path> filesUnder(const std::filesystem::path& dir,
                                              const std::string& suffix,
                                              const std::set<std::filesystem::path>& skip = {});
/// An embedded image linking to its file, captioned with its path relative to `base`.
std::string figure(const std::filesystem::path& png, const std::filesystem::path& base);
/// A link to `file` relative to `base`; empty if the file does not exist.
std::string link(const std::filesystem::path& file, const std::filesystem::path& base,
                 const std::string& text);
/// One CSV line split into fields (RFC 4180 quotes).
std::vector<std::string> splitCsvLine(const std::string& line);
/// The number `s` starts with, if any.
bool leadingNumber(const std::string& s, double& v);
/// `s` with every character but letters, digits, '.', '_' and '-' made '_' (a file name).
std::string safeFileName(std::string s);
/// A number for a CSV table, to 10 significant digits; empty for NaN.
std::string csvNumber(double v);

}  // namespace powderbed::render::html_parts
