#include "powderbed/module.hpp"

#include <algorithm>

#include "powderbed/interrupt.hpp"

namespace powderbed {

std::uint64_t mixSeed(std::uint64_t seed, const std::string& salt) {
  // FNV-1a of the salt, then splitmix64 of the combination.
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : salt) {
    h ^= c;
    h *= 1099511628211ull;
  }
  std::uint64_t z = seed ^ (h + 0x9e3779b97f4a7c15ull + (seed << 6) + (seed >> 2));
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

RunContext::RunContext(const Shared& shared, std::string node_path, std::filesystem::path node_dir,
                       VariableScope variables, int iteration)
    : shared_(shared),
      node_path_(std::move(node_path)),
      node_dir_(std::move(node_dir)),
      variables_(std::move(variables)),
      iteration_(iteration),
      rng_(mixSeed(shared.seed, node_path_)) {}

const std::filesystem::path& RunContext::nodeDir() {
  if (!node_dir_made_) {
    std::filesystem::create_directories(node_dir_);
    node_dir_made_ = true;
  }
  return node_dir_;
}

void RunContext::metric(const std::string& name, double value, const std::string& unit) {
  if (shared_.metrics) shared_.metrics->add({node_path_, iteration_, {name, value, unit}});
  shared_.logger->debug(node_path_, "metric " + name + " = " + std::to_string(value) + " " + unit);
}

bool RunContext::stopRequested() const {
  return powderbed::stopRequested();
}

namespace {
bool samePorts(const std::vector<PortSpec>& a, const std::vector<PortSpec>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].name != b[i].name || a[i].types != b[i].types || a[i].required != b[i].required)
      return false;
  return true;
}
}  // namespace

void ModuleRegistry::add(ModuleInfo info) {
  if (info.name.empty() || !info.make)
    throw std::logic_error("a module needs a name and a factory");
  for (const auto& o : info.outputs)
    if (o.types.size() != 1)
      throw std::logic_error("module '" + info.name + "': output '" + o.name +
                             "' must have exactly one type");
  auto it = modules_.find(info.name);
  if (it != modules_.end()) {
    const ModuleInfo& old = it->second;
    bool same = samePorts(old.inputs, info.inputs) && samePorts(old.outputs, info.outputs) &&
                old.params.size() == info.params.size();
    for (std::size_t i = 0; same && i < old.params.size(); ++i)
      same = old.params[i].name == info.params[i].name && old.params[i].type == info.params[i].type;
    if (!same)
      throw std::logic_error("two different modules are registered as '" + info.name + "'");
    return;
  }
  modules_.emplace(info.name, std::move(info));
}

const ModuleInfo* ModuleRegistry::find(const std::string& name) const {
  auto it = modules_.find(name);
  return it == modules_.end() ? nullptr : &it->second;
}

std::vector<const ModuleInfo*> ModuleRegistry::all() const {
  std::vector<const ModuleInfo*> v;
  for (const auto& kv : modules_)
    v.push_back(&kv.second);
  return v;
}

std::optional<IterationPath> splitIterationPath(const std::string& path) {
  const std::size_t open = path.find('['), close = path.find("].");
  if (open == std::string::npos || close == std::string::npos || close < open + 2)
    return std::nullopt;
  const std::string digits = path.substr(open + 1, close - open - 1);
  if (digits.size() > 9 ||
      !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  return IterationPath{path.substr(0, open), std::stoll(digits), path.substr(close + 2)};
}

}  // namespace powderbed
