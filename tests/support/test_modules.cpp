#include "test_modules.hpp"

#include <fstream>
#include <random>

#include "powderbed/interrupt.hpp"

namespace powderbed::testing {

std::vector<std::string>& executionLog() {
  static std::vector<std::string> log;
  return log;
}

namespace {

template <class F>
struct Lambda final : Module {
  explicit Lambda(F f) : f_(std::move(f)) {}
  void run(RunContext& ctx, PortData& io) override {
    executionLog().push_back(ctx.nodePath());
    f_(ctx, io);
  }
  F f_;
};

template <class F>
std::unique_ptr<Module> lambda(F f) {
  return std::make_unique<Lambda<F>>(std::move(f));
}

}  // namespace

ProductCodec sphereTextCodec() {
  ProductCodec c;
  c.extension = ".txt";
  c.save = [](const Product& p, const MaterialTable&, const std::filesystem::path& f) {
    std::ofstream out(f);
    out.precision(17);
    const BodyStore& b = dynamic_cast<const ParticlesProduct&>(p).bodies;
    for (std::size_t i = 0; i < b.size(); ++i)
      out << b.px[i] << " " << b.py[i] << " " << b.pz[i] << " " << b.radius[i] << "\n";
  };
  c.load = [](const std::filesystem::path& f, MaterialTable&) -> std::shared_ptr<const Product> {
    auto out = std::make_shared<ParticlesProduct>();
    std::ifstream in(f);
    double x, y, z, r;
    while (in >> x >> y >> z >> r)
      out->bodies.addSphere({x, y, z}, r, 0, 1000.0);
    return out;
  };
  return c;
}

void registerTestModules(ModuleRegistry& r) {
  executionLog().clear();
  {
    ModuleInfo m;
    m.name = "t_source";
    m.summary = "test: makes spheres";
    m.outputs = {{"particles", {product::kParticles}, true, "spheres"}};
    m.params = {param::integer("count", "spheres").def("1").min(0),
                param::real("radius", UnitKind::kLength, "radius").def("10 um").positive()};
    m.make = [](const Params& p) {
      const long long n = p.integer("count");
      const double rad = p.real("radius");
      return lambda([n, rad](RunContext& ctx, PortData& io) {
        auto out = std::make_shared<ParticlesProduct>();
        for (long long i = 0; i < n; ++i)
          out->bodies.addSphere({static_cast<double>(i) * 3 * rad, 0, rad}, rad, 0, 1000.0);
        std::ofstream(ctx.nodeDir() / "made.txt") << n << "\n";
        io.setOutput("particles", out);
      });
    };
    r.add(m);
  }
  {
    ModuleInfo m;
    m.name = "t_grow";
    m.summary = "test: adds spheres";
    m.inputs = {{"particles", {product::kParticles}, true, "input"}};
    m.outputs = {{"particles", {product::kParticles}, true, "input plus new spheres"}};
    m.params = {param::integer("add", "spheres to add").def("1").min(0),
                param::real("z", UnitKind::kLength, "height of the new spheres").def("0 m")};
    m.make = [](const Params& p) {
      const long long n = p.integer("add");
      const double z = p.real("z");
      return lambda([n, z](RunContext& ctx, PortData& io) {
        auto out = std::make_shared<ParticlesProduct>(*io.input<ParticlesProduct>("particles"));
        for (long long i = 0; i < n; ++i)
          out->bodies.addSphere({0, 0, z}, 1e-6, 0, 1000.0);
        ctx.metric("count", static_cast<double>(out->bodies.size()), "1");
        ctx.metric("z", z, "m");
        io.setOutput("particles", out);
      });
    };
    r.add(m);
  }
  {
    ModuleInfo m;
    m.name = "t_sink";
    m.summary = "test: measures spheres";
    m.inputs = {{"particles", {product::kParticles}, true, "input"}};
    m.outputs = {{"metrics", {product::kMetrics}, true, "count"}};
    m.make = [](const Params&) {
      return lambda([](RunContext& ctx, PortData& io) {
        const auto& b = io.input<ParticlesProduct>("particles")->bodies;
        double zmax = 0;
        for (double z : b.pz)
          zmax = std::max(zmax, z);
        ctx.metric("count", static_cast<double>(b.size()), "1");
        ctx.metric("z_max", zmax, "m");
        auto out = std::make_shared<MetricsProduct>();
        out->metrics.push_back({"count", static_cast<double>(b.size()), "1"});
        io.setOutput("metrics", out);
      });
    };
    r.add(m);
  }
  {
    ModuleInfo m;
    m.name = "t_images";
    m.summary = "test: makes an image list";
    m.outputs = {{"images", {product::kImages}, true, "files"}};
    m.make = [](const Params&) {
      return lambda([](RunContext&, PortData& io) {
        io.setOutput("images", std::make_shared<ImagesProduct>());
      });
    };
    r.add(m);
  }
  {
    ModuleInfo m;
    m.name = "t_bed";
    m.summary = "test: reads a bed";
    m.inputs = {{"bed", {product::kBed}, true, "a bed"}};
    m.outputs = {{"metrics", {product::kMetrics}, true, "nothing"}};
    m.make = [](const Params&) {
      return lambda([](RunContext&, PortData& io) {
        io.setOutput("metrics", std::make_shared<MetricsProduct>());
      });
    };
    r.add(m);
  }
  {
    ModuleInfo m;
    m.name = "t_fail";
    m.summary = "test: always fails (on its `limit`, as bad input, where one is set)";
    m.inputs = {{"particles", {product::kParticles}, false, "ignored"}};
    m.outputs = {{"particles", {product::kParticles}, true, "never made"}};
    m.params = {param::real("limit", UnitKind::kDimensionless, "refused at run time").def("0")};
    m.make = [](const Params& p) {
      const double limit = p.real("limit");
      return lambda([limit](RunContext& ctx, PortData&) {
        std::ofstream(ctx.nodeDir() / "partial.txt") << "written before the failure\n";
        if (limit > 0) throw ParamError("limit", "limit is above what the bodies allow");
        throw std::runtime_error("deliberate failure");
      });
    };
    r.add(m);
  }
  {
    ModuleInfo m;
    m.name = "t_response";
    m.summary = "test: a known response to its parameters, with seeded noise";
    m.params = {param::real("x", UnitKind::kDimensionless, "x").def("0"),
                param::real("y", UnitKind::kDimensionless, "y").def("0"),
                param::real("noise", UnitKind::kDimensionless, "noise sd").def("0").nonNegative(),
                param::real("speed", UnitKind::kVelocity, "a dimensioned input").def("0 m/s"),
                param::string("material", "a material whose friction is recorded").optional()};
    m.make = [](const Params& p) {
      const double x = p.real("x"), y = p.real("y"), noise = p.real("noise");
      const double speed = p.real("speed");
      const std::string material = p.isSet("material") ? p.string("material") : "";
      return lambda([=](RunContext& ctx, PortData&) {
        std::normal_distribution<double> n(0.0, 1.0);
        const double e1 = n(ctx.rng()), e2 = n(ctx.rng());
        ctx.metric("u", 10.0 + 40.0 * x + 10.0 * y + noise * e1, "1");
        ctx.metric("v", 5.0 + 30.0 * x - 20.0 * y + noise * e2, "1");
        ctx.metric("speed", speed, "m/s");
        std::ofstream(ctx.nodeDir() / "top_dir.txt") << ctx.topDir().string();
        if (!material.empty()) {
          const std::int32_t id = ctx.materials().find(material);
          if (id < 0) throw std::runtime_error("no material " + material);
          ctx.metric("friction", ctx.materials()[id].friction, "1");
          ctx.metric("rolling_friction", ctx.materials()[id].rolling_friction, "1");
        }
      });
    };
    r.add(m);
  }
  {
    ModuleInfo m;
    m.name = "t_cache";
    m.summary = "test: finds or leaves a mark in the run's cache folder";
    m.outputs = {{"metrics", {product::kMetrics}, true, "reused"}};
    m.make = [](const Params&) {
      return lambda([](RunContext& ctx, PortData& io) {
        const auto mark = ctx.cacheDir() / "mark";
        const bool reused = std::filesystem::exists(mark);
        if (!reused) {
          std::filesystem::create_directories(ctx.cacheDir());
          std::ofstream(mark) << ctx.runDir().string() << "\n";
        }
        ctx.metric("reused", reused ? 1.0 : 0.0, "1");
        auto out = std::make_shared<MetricsProduct>();
        out->metrics.push_back({"reused", reused ? 1.0 : 0.0, "1"});
        io.setOutput("metrics", out);
      });
    };
    r.add(m);
  }
  {
    ModuleInfo m;
    m.name = "t_stop";
    m.summary = "test: requests a stop";
    m.outputs = {{"particles", {product::kParticles}, true, "empty"}};
    m.make = [](const Params&) {
      return lambda([](RunContext& ctx, PortData& io) {
        ctx.metric("before_stop", 1.0, "1");
        requestStop();
        io.setOutput("particles", std::make_shared<ParticlesProduct>());
      });
    };
    r.add(m);
  }
}

}  // namespace powderbed::testing
