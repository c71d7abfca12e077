#include "dem/step_driver.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <ostream>

#include "bed_io/bed_io.hpp"
#include "powderbed/interrupt.hpp"

namespace powderbed::dem {

namespace fs = std::filesystem;

namespace {

constexpr long long kSlice = 200;
constexpr const char* kFile = "checkpoint.h5";

std::string joinLines(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v)
    out += s + "\n";
  return out;
}

}  // namespace

void LoopState::set(const std::string& name, double v) {
  for (auto& [n, x] : values)
    if (n == name) {
      x = v;
      return;
    }
  values.emplace_back(name, v);
}

double LoopState::get(const std::string& name) const {
  for (const auto& [n, x] : values)
    if (n == name) return x;
  throw CheckpointError("the checkpoint has no loop value '" + name +
                        "' (written by another version of powderbed?)");
}

double LoopState::get(const std::string& name, double fallback) const {
  for (const auto& [n, x] : values)
    if (n == name) return x;
  return fallback;
}

StepDriver::StepDriver(RunContext& ctx, const MaterialTable& mats, std::string module,
                       double interval_s)
    : ctx_(ctx), mats_(mats), module_(std::move(module)), interval_s_(interval_s) {}

StepDriver::~StepDriver() = default;

std::optional<Checkpoint> StepDriver::resumeFrom() const {
  if (!ctx_.resuming()) return std::nullopt;
  const fs::path path = const_cast<RunContext&>(ctx_).nodeDir() / kFile;
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  Checkpoint ck;
  ck.file = path.string();
  BedExtra x;
  MaterialTable mats = mats_;  // the checkpoint's materials are the run's own
  try {
    ck.bed = readBedFile(path.string(), mats, &x);
  } catch (const std::exception& e) {
    throw CheckpointError("checkpoint " + path.string() + " cannot be read: " + e.what());
  }
  auto bad = [&](const std::string& why) {
    return CheckpointError("checkpoint " + path.string() + " " + why);
  };
  const std::string* module = x.text("module");
  const std::string* node = x.text("node");
  if (!module || !node) throw bad("has no module and node names (not a checkpoint?)");
  if (*module != module_ || *node != ctx_.nodePath())
    throw bad("was written by node '" + *node + "' (" + *module + "), not by '" + ctx_.nodePath() +
              "' (" + module_ + ")");
  if (!ck.bed.engine_state) throw bad("holds no engine state");
  const std::vector<double>* names_ok = x.values("values");
  const std::string* names = x.text("value_names");
  const std::vector<double>* rows = x.values("rows");
  const std::vector<double>* width = x.values("row_width");
  const std::vector<double>* driver = x.values("driver");
  const std::vector<double>* loads = x.values("loads");
  if (!names_ok || !names || !rows || !width || width->size() != 1 || !driver ||
      driver->size() != 3 || !loads)
    throw bad("lacks part of the loop state");
  std::vector<std::string> keys;
  {
    std::string cur;
    for (char c : *names) {
      if (c == '\n') {
        keys.push_back(cur);
        cur.clear();
      } else {
        cur += c;
      }
    }
    if (!cur.empty()) keys.push_back(cur);
  }
  if (keys.size() != names_ok->size()) throw bad("has loop values that do not match their names");
  for (std::size_t k = 0; k < keys.size(); ++k)
    ck.loop.values.emplace_back(keys[k], (*names_ok)[k]);
  const auto w = static_cast<std::size_t>((*width)[0]);
  if (w == 0 ? !rows->empty() : rows->size() % w != 0) throw bad("has cut time-series rows");
  for (std::size_t r = 0; w && r < rows->size() / w; ++r)
    ck.loop.rows.emplace_back(rows->begin() + static_cast<std::ptrdiff_t>(r * w),
                              rows->begin() + static_cast<std::ptrdiff_t>((r + 1) * w));
  ck.done = static_cast<long long>((*driver)[0]);
  ck.expected = static_cast<std::uint64_t>((*driver)[1]);
  ck.pending = static_cast<long long>((*driver)[2]);
  ck.loads = *loads;
  return ck;
}

std::unique_ptr<Engine> StepDriver::makeEngine(const std::optional<Checkpoint>& ck,
                                               BodyStore bodies, const EngineState* state,
                                               const EngineSettings& settings,
                                               const std::vector<WallSpec>& walls,
                                               const std::string& periodic_key) const {
  std::unique_ptr<Engine> engine;
  try {
    if (ck)
      engine = std::make_unique<Engine>(ck->bed.bodies, mats_, settings, walls,
                                        ck->bed.engine_state.get());
    else
      engine = std::make_unique<Engine>(std::move(bodies), mats_, settings, walls, state);
  } catch (const PeriodicBoxError& e) {
    // Bodies whose size validate could not bound (a bed file, a particle list).
    if (periodic_key.empty()) throw std::runtime_error(e.what());
    throw ParamError(periodic_key, e.what());
  } catch (const TimeStepError& e) {
    // Known only once the bodies are: the smallest contact sphere sets the estimate.
    throw ParamError("dt", e.what());
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  if (ck && !engine->resumedExactly())
    throw CheckpointError("checkpoint " + ck->file +
                          " does not fit this node's bodies, walls or time step");
  return engine;
}

void StepDriver::start(Engine& eng, std::uint64_t expected_steps,
                       std::function<void(LoopState&)> save, std::function<void()> on_stop,
                       const char* during) {
  eng_ = &eng;
  expected_ = expected_steps;
  progress_ = std::make_unique<Progress>(ctx_.progress(), ctx_.nodePath(), expected_steps);
  save_ = std::move(save);
  on_stop_ = std::move(on_stop);
  during_ = during;
  last_checkpoint_ = std::chrono::steady_clock::now();
}

void StepDriver::resume(const Checkpoint& ck) {
  done_ = ck.done;
  expected_ = ck.expected;
  pending_ = ck.pending;
  try {
    eng_->setLoadSums(ck.loads);
  } catch (const std::invalid_argument&) {
    throw CheckpointError("checkpoint " + ck.file + " watched other wall loads than this node");
  }
  progress_->setTotal(expected_);
  progress_->setStart(static_cast<std::uint64_t>(done_));
  ctx_.info("going on from checkpoint " + ck.file +
            " at t = " + formatQuantity(eng_->time(), UnitKind::kTime) + " (" +
            std::to_string(done_) + " steps done)");
}

void StepDriver::setDone(long long steps) {
  done_ = steps;
  progress_->update(static_cast<std::uint64_t>(done_));
}

void StepDriver::setExpected(std::uint64_t steps) {
  expected_ = steps;
  progress_->setTotal(steps);
}

void StepDriver::advance(long long n) {
  long long left = n;
  if (pending_) {
    left = *pending_;
    pending_.reset();
  }
  while (left > 0) {
    const long long slice = std::min(left, kSlice);
    eng_->step(slice);
    left -= slice;
    done_ += slice;
    progress_->update(static_cast<std::uint64_t>(done_));
    watch_(*eng_, *progress_, ctx_);
    if (stopRequested()) {
      checkpoint(left);
      if (on_stop_) on_stop_();
      ctx_.warn("interrupted at t = " + formatQuantity(eng_->time(), UnitKind::kTime) +
                "; checkpoint, bed and series saved (powderbed run --resume " +
                ctx_.topDir().string() + " goes on)");
      throw Interrupted{during_};
    }
    if (interval_s_ > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint_)
                .count() >= interval_s_)
      checkpoint(left);
  }
}

bool StepDriver::settle(const SettleRule& rule, const char* what, long long per_output, double t0,
                        double wait, const std::function<void()>& record) {
  while (resumingInside() || eng_->time() - t0 < rule.max_time) {
    advance(per_output);
    record();
    if (eng_->time() - t0 < wait) continue;
    const SettleRule::Reading r = rule.read(*eng_);
    if (rule.met(r)) {
      ctx_.info(std::string(what) + " settled in " +
                formatQuantity(eng_->time() - t0, UnitKind::kTime) + " (" + rule.describe(r) + ")");
      return true;
    }
  }
  ctx_.warn(std::string(what) + " not settled after " +
            formatQuantity(rule.max_time, UnitKind::kTime) + " (" +
            rule.describe(rule.read(*eng_)) + ")" + rule.diagnose(*eng_));
  return false;
}

std::runtime_error StepDriver::lastGood(const EngineError& e) {
  const std::string saved = (ctx_.nodeDir() / "last_good.h5").string();
  BedProduct last;
  last.bodies = eng_->lastGoodState();
  writeBedFile(last, mats_, saved);
  return std::runtime_error(std::string(e.what()) + " Saved to " + saved + ".");
}

void StepDriver::snapshot(const Engine& eng, int index) const {
  char name[32];
  std::snprintf(name, sizeof name, "bed_%04d.h5", index);
  writeBedFile(eng.snapshot(), mats_, (ctx_.nodeDir() / name).string());
}

void StepDriver::checkpoint(long long left_of_advance) {
  LoopState st;
  if (save_) save_(st);
  BedExtra x;
  x.texts.emplace_back("module", module_);
  x.texts.emplace_back("node", ctx_.nodePath());
  std::vector<std::string> keys;
  std::vector<double> values;
  for (const auto& [k, v] : st.values) {
    keys.push_back(k);
    values.push_back(v);
  }
  x.texts.emplace_back("value_names", joinLines(keys));
  x.numbers.emplace_back("values", values);
  const std::size_t w = st.rows.empty() ? 0 : st.rows.front().size();
  std::vector<double> rows;
  for (const auto& r : st.rows)
    rows.insert(rows.end(), r.begin(), r.end());
  x.numbers.emplace_back("rows", rows);
  x.numbers.emplace_back("row_width", std::vector<double>{static_cast<double>(w)});
  x.numbers.emplace_back(
      "driver", std::vector<double>{static_cast<double>(done_), static_cast<double>(expected_),
                                    static_cast<double>(left_of_advance)});
  x.numbers.emplace_back("loads", eng_->loadSums());
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path path = ctx_.nodeDir() / kFile;
  writeBedFile(eng_->snapshot(), mats_, path.string(), &x);
  last_checkpoint_ = std::chrono::steady_clock::now();
  std::error_code ec;
  const auto bytes = fs::file_size(path, ec);
  char msg[160];
  std::snprintf(msg, sizeof msg, "checkpoint at t = %s: %.1f MB in %.2f s",
                formatQuantity(eng_->time(), UnitKind::kTime).c_str(),
                ec ? 0.0 : static_cast<double>(bytes) / 1e6,
                std::chrono::duration<double>(last_checkpoint_ - t0).count());
  ctx_.debug(msg);
}

void StepDriver::finish() {
  std::error_code ec;
  fs::remove(ctx_.nodeDir() / kFile, ec);
}

void appendRow(TimeSeriesProduct& series, std::ostream& csv, const std::vector<double>& row) {
  char buf[32];
  for (std::size_t k = 0; k < row.size() && k < series.columns.size(); ++k) {
    series.columns[k].push_back(row[k]);
    std::snprintf(buf, sizeof buf, "%.10g", row[k]);
    csv << (k ? "," : "") << buf;
  }
  csv << "\n";
  if (!csv) throw std::runtime_error(seriesWriteError());
}

std::string seriesWriteError() {
  return std::string("the node's timeseries.csv cannot be written (") + std::strerror(errno) +
         "); the run stops here";
}

std::vector<std::vector<double>> seriesRows(const TimeSeriesProduct& series) {
  const std::size_t n = series.columns.empty() ? 0 : series.columns.front().size();
  std::vector<std::vector<double>> rows(n);
  for (std::size_t r = 0; r < n; ++r)
    for (const auto& col : series.columns)
      rows[r].push_back(col[r]);
  return rows;
}

ParamSpec checkpointIntervalParam() {
  return param::real("checkpoint_interval", UnitKind::kTime,
                     "wall-clock time between checkpoints (the engine's whole state, for "
                     "`powderbed run --resume`); one is also written when the run is "
                     "interrupted; 0 s: only then")
      .def("10 min")
      .nonNegative();
}

void checkPeriodicLength(const ProductFacts& in, double length, char axis, double skin,
                         const std::string& key) {
  const auto r = in.find(facts::kMaxContactRadius);
  if (r == in.end()) return;
  const double cell = 2.0 * r->second + skin;
  if (length >= 2.0 * cell) return;
  throw ParamError(key, std::string("the periodic length along ") + axis + " (" +
                            formatQuantity(length, UnitKind::kLength) +
                            ") is under the 2 neighbour cells the incoming powder needs: it may "
                            "hold contact spheres up to " +
                            formatQuantity(r->second, UnitKind::kLength) +
                            " in radius (half the largest size its generator can draw, or a "
                            "fibre), so at least " +
                            formatQuantity(2.0 * cell, UnitKind::kLength) +
                            "; widen it, or cap the sizes (the generator's size_max)");
}

ProductFacts inputFacts(const PortFacts& in, const std::string& port) {
  const auto it = in.find(port);
  return it == in.end() ? ProductFacts{} : it->second;
}

ProductFacts movedBodies(const ProductFacts& before) {
  ProductFacts out;
  if (const auto r = before.find(facts::kMaxContactRadius); r != before.end())
    out[facts::kMaxContactRadius] = r->second;
  return out;
}

}  // namespace powderbed::dem
