// The Python module `jampack._jampack` (pybind11), imported by python/jampack/__init__.py.
//
// A binding only: every stage calls the functions the command line calls, with the options
// the command line builds from the same flags: apps/generate.cpp RunGenerate, apps/compress.cpp
// RunCompress, apps/sweep.cpp RunSweep, apps/analyze.cpp AnalyzeState, apps/report.cpp
// RunReport, apps/dem_protocol.cpp RunPaperProtocol (compiled into this module), which call the
// library. Keywords are the command-line flags with '_' for '-'; SI units; error messages are
// the CLI's (they name the flag, e.g. "--pressure must be ...").
#include "analyze.h"
#include "common.h"
#include "compress.h"
#include "dem_args.h"
#include "dem_protocol.h"
#include "generate.h"
#include "report.h"
#include "soft_options.h"
#include "sweep.h"

#include "jampack/analysis/contact_forces.h"
#include "jampack/core/error.h"
#include "jampack/core/limits.h"
#include "jampack/core/size_distribution.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/io/formats.h"
#include "jampack/soft/frictional.h"
#include "jampack/stiffness/jamming_verdict.h"
#include "jampack/stiffness/moduli.h"
#include "jampack/version.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace py = pybind11;
using namespace jampack;
using app::SoftArgs;

namespace {

static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles for the numpy views");

// --- JSON <-> Python (through the json module: the meta header is free-form JSON) ---
py::object JsonToPy(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }
nlohmann::json PyToJson(py::handle o) {
  const std::string s = py::module_::import("json").attr("dumps")(o, py::arg("allow_nan") = false).cast<std::string>();
  return nlohmann::json::parse(s);
}

// --- numpy helpers ---
using DArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::vector<Vec3> ToVec3s(py::handle obj, const char* name, std::optional<std::size_t> n = std::nullopt) {
  DArray a = DArray::ensure(obj);
  if (!a) throw py::type_error(std::string(name) + " must be an array of floats");
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw Error(std::string(name) + " must be an (N, 3) array (got " + std::to_string(a.ndim()) + " dimensions)");
  if (n && static_cast<std::size_t>(a.shape(0)) != *n)
    throw Error(std::string(name) + " must have N = " + std::to_string(*n) + " rows (got " +
                std::to_string(a.shape(0)) + ")");
  std::vector<Vec3> v(a.shape(0));
  auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) v[i] = Vec3(r(i, 0), r(i, 1), r(i, 2));
  return v;
}

std::vector<double> ToDoubles(py::handle obj, const char* name, std::optional<std::size_t> n = std::nullopt) {
  DArray a = DArray::ensure(obj);
  if (!a) throw py::type_error(std::string(name) + " must be an array of floats");
  if (a.ndim() != 1) throw Error(std::string(name) + " must be an (N,) array");
  if (n && static_cast<std::size_t>(a.shape(0)) != *n)
    throw Error(std::string(name) + " must have N = " + std::to_string(*n) + " entries (got " +
                std::to_string(a.shape(0)) + ")");
  return std::vector<double>(a.data(), a.data() + a.shape(0));
}

Box ToBox(py::handle obj) {
  DArray a = DArray::ensure(obj);
  if (!a) throw py::type_error("box must be an array of floats");
  Mat3 h = Mat3::Zero();
  if (a.ndim() == 1 && a.shape(0) == 3) {
    for (int k = 0; k < 3; ++k) h(k, k) = a.data()[k];
  } else if (a.ndim() == 2 && a.shape(0) == 3 && a.shape(1) == 3) {
    auto r = a.unchecked<2>();
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) h(i, k) = r(i, k);
  } else {
    throw Error("box must be a (3, 3) cell matrix (columns = cell vectors) or 3 lengths [m]");
  }
  Box b = Box::FromMatrix(h);
  std::string why;
  if (!b.IsValid(&why)) throw Error("box: " + why);
  return b;
}

// A writable (N, 3) view of a vector of Vec3 owned by `base` (the State object).
py::array Vec3View(std::vector<Vec3>& v, py::handle base) {
  return py::array_t<double>({static_cast<py::ssize_t>(v.size()), py::ssize_t(3)},
                             {static_cast<py::ssize_t>(sizeof(Vec3)), static_cast<py::ssize_t>(sizeof(double))},
                             v.empty() ? nullptr : v.front().data(), base);
}
py::array MatCopy(const Mat3& m) {
  py::array_t<double> a({py::ssize_t(3), py::ssize_t(3)});
  auto w = a.mutable_unchecked<2>();
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) w(i, k) = m(i, k);
  return a;
}
py::array Mat6Copy(const Matrix6& m) {
  py::array_t<double> a({py::ssize_t(6), py::ssize_t(6)});
  auto w = a.mutable_unchecked<2>();
  for (int i = 0; i < 6; ++i)
    for (int k = 0; k < 6; ++k) w(i, k) = m(i, k);
  return a;
}
// Optional per-particle arrays (velocities, rotations): set in place when the size is kept, so
// that views handed out earlier stay valid (the storage never shrinks).
void SetOptionalVec3(std::vector<Vec3>& dst, py::handle value, std::size_t n, const char* name) {
  if (value.is_none()) {
    dst.clear();  // capacity kept: earlier views point at valid (stale) memory
    return;
  }
  const std::vector<Vec3> v = ToVec3s(value, name, n);
  dst.resize(n);
  std::copy(v.begin(), v.end(), dst.begin());
}

// --- keyword arguments: the command-line flags with '_' for '-' ---
class Kw {
 public:
  Kw(const char* function, const py::kwargs& kw) : function_(function), kw_(kw) {}
  bool Has(const char* name) {
    used_.insert(name);
    return kw_.contains(name) && !kw_[name].is_none();
  }
  py::object Get(const char* name) {
    used_.insert(name);
    return kw_.contains(name) ? py::reinterpret_borrow<py::object>(kw_[name]) : py::none();
  }
  std::optional<double> OptDouble(const char* name) {
    py::object o = Get(name);
    if (o.is_none()) return std::nullopt;
    if (py::isinstance<py::bool_>(o) || !(py::isinstance<py::float_>(o) || py::isinstance<py::int_>(o) ||
                                          py::hasattr(o, "__float__")))
      throw py::type_error(std::string(function_) + "(): " + name + " must be a number");
    return o.cast<double>();
  }
  double Double(const char* name, double def) { return OptDouble(name).value_or(def); }
  long long Int(const char* name, long long def) {
    py::object o = Get(name);
    if (o.is_none()) return def;
    if (py::isinstance<py::bool_>(o) || !py::isinstance<py::int_>(o))
      throw py::type_error(std::string(function_) + "(): " + name + " must be an int");
    return o.cast<long long>();
  }
  bool Bool(const char* name, bool def) {
    py::object o = Get(name);
    if (o.is_none()) return def;
    if (!py::isinstance<py::bool_>(o)) throw py::type_error(std::string(function_) + "(): " + name + " must be a bool");
    return o.cast<bool>();
  }
  // A sequence of numbers (None: empty).
  std::vector<double> Doubles(const char* name) {
    py::object o = Get(name);
    if (o.is_none()) return {};
    if (py::isinstance<py::str>(o) || !py::isinstance<py::sequence>(o))
      throw py::type_error(std::string(function_) + "(): " + name + " must be a sequence of numbers");
    std::vector<double> v;
    for (py::handle x : o.cast<py::sequence>()) {
      if (py::isinstance<py::bool_>(x) || !(py::isinstance<py::float_>(x) || py::isinstance<py::int_>(x)))
        throw py::type_error(std::string(function_) + "(): " + name + " must be a sequence of numbers");
      v.push_back(x.cast<double>());
    }
    return v;
  }
  std::string Str(const char* name, const std::string& def) {
    py::object o = Get(name);
    if (o.is_none()) return def;
    if (!py::isinstance<py::str>(o)) throw py::type_error(std::string(function_) + "(): " + name + " must be a str");
    return o.cast<std::string>();
  }
  // TypeError for a keyword the function does not take (a typo must not be ignored).
  void CheckAllUsed() const {
    for (auto item : kw_) {
      const std::string k = item.first.cast<std::string>();
      if (!used_.count(k))
        throw py::type_error(std::string(function_) + "() got an unexpected keyword argument '" + k + "'");
    }
  }
  // "jampack.generate(n=100, seed=1, pressure=100000.0)" for the provenance header.
  std::string Call() const {
    std::string s = std::string("jampack.") + function_ + "(";
    bool first = true;
    for (auto item : kw_) {
      const std::string k = item.first.cast<std::string>();
      if (k == "callback") continue;
      s += (first ? "" : ", ") + k + "=" + py::repr(item.second).cast<std::string>();
      first = false;
    }
    return s + ")";
  }

 private:
  const char* function_;
  const py::kwargs& kw_;
  std::set<std::string> used_;
};

// The soft-stage flags of generate and compress (apps/soft_options.h SoftArgs::AddTo).
SoftArgs SoftFromKw(Kw& kw, bool* force_tol_given) {
  SoftArgs s;
  s.law = kw.Str("law", s.law);
  s.shear_modulus = kw.Double("shear_modulus", s.shear_modulus);
  s.poisson = kw.Double("poisson", s.poisson);
  s.epsilon = kw.Double("epsilon", s.epsilon);
  s.minimizer = kw.Str("minimizer", s.minimizer);
  *force_tol_given = kw.Has("force_tol");
  s.force_tolerance = kw.Double("force_tol", s.force_tolerance);
  s.max_step = kw.Double("max_step", s.max_step);
  s.max_strain_step = kw.Double("max_strain_step", s.max_strain_step);
  s.pressure_tolerance = kw.Double("pressure_tol", s.pressure_tolerance);
  s.relax_cell = kw.Str("relax_cell", s.relax_cell);
  s.force_threads = static_cast<int>(kw.Int("force_threads", s.force_threads));
  return s;
}

// apps/common.cpp RequirePositiveIfGiven with a keyword: None is "not given", anything else
// must be finite and > 0 (the CLI's message, naming the flag).
double PositiveIfGiven(const std::optional<double>& v, const char* flag, const std::string& unit) {
  if (!v) return 0.0;
  if (!(*v > 0.0) || !std::isfinite(*v)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", *v);
    throw Error(std::string(flag) + " must be a finite value > 0" + (unit.empty() ? "" : " [" + unit + "]") +
                " (got " + buf + "; leave the option out for none)");
  }
  return *v;
}

// --- progress: the library's Reporter, forwarded to a Python callable ---
// OnProgress is called from the stage (GIL released); it takes the GIL, checks for Ctrl-C and
// calls callback({"stage", "fraction", "line", "milestone"}) (milestone: a result line, e.g. one
// jamming-point trial or protocol step, rather than a status line); a return value that is not None and false
// (False, 0) stops the stage (Reporter: return false -> the stage ends with kUserStopped). An
// exception in the callback (or KeyboardInterrupt) stops the stage too and is re-raised after it.
class PyReporter : public Reporter {
 public:
  explicit PyReporter(py::object callback) : callback_(std::move(callback)) {}
  bool OnProgress(const Progress& p) override {
    if (stopped_) return false;
    if (callback_.is_none()) {
      // Only Ctrl-C to check: take the GIL at most every 0.2 s (a busy Python thread holds it
      // for up to the switch interval, 5 ms, which every report would otherwise wait for).
      const auto now = std::chrono::steady_clock::now();
      if (now - last_check_ < std::chrono::milliseconds(200)) return true;
      last_check_ = now;
    }
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      ++calls_;
      if (callback_.is_none()) return true;
      py::dict d;
      d["stage"] = p.stage;
      d["fraction"] = p.fraction >= 0.0 ? py::object(py::float_(p.fraction)) : py::object(py::none());
      d["line"] = p.line;
      d["milestone"] = p.milestone;
      py::object r = callback_(d);
      if (!r.is_none() && !r.cast<bool>()) stopped_ = true;
    } catch (py::error_already_set& e) {
      error_ = std::make_shared<py::error_already_set>(std::move(e));
      stopped_ = true;
    }
    return !stopped_;
  }
  bool stopped() const { return stopped_; }
  long long calls() const { return calls_; }
  // With the GIL held, after the stage: re-raise the callback's exception.
  void Rethrow() {
    if (error_) {
      auto e = std::move(error_);
      throw *e;
    }
  }

 private:
  py::object callback_;
  bool stopped_ = false;
  long long calls_ = 0;  // reports seen by Python (all of them with a callback)
  std::chrono::steady_clock::time_point last_check_{};
  std::shared_ptr<py::error_already_set> error_;
};

// Runs f() with the GIL released, then re-raises an exception of the callback.
template <class F>
auto Released(PyReporter& reporter, F&& f) -> decltype(f()) {
  std::optional<decltype(f())> r;
  {
    py::gil_scoped_release nogil;
    r.emplace(f());
  }
  reporter.Rethrow();
  return std::move(*r);
}

nlohmann::json PythonProvenance(const Kw& kw) {
  nlohmann::json p = app::Provenance();
  p["command"] = kw.Call();
  p["interface"] = "python";
  return p;
}

// The contact law for a given state (moduli, contact_forces): each of law, shear_modulus,
// poisson, epsilon given as a keyword wins; the others come from the state's typed law (or, for
// files of format version 1, the law its provenance records), else the defaults (what the CLI's
// StateLawArgs::ForState does per flag).
ContactLaw LawForState(Kw& kw, const State& state, std::string* description) {
  app::LawOverrides given;
  if (kw.Has("law")) given.law = kw.Str("law", "");
  given.shear_modulus = kw.OptDouble("shear_modulus");
  given.poisson = kw.OptDouble("poisson");
  given.epsilon = kw.OptDouble("epsilon");
  app::LawSource from;
  const ContactLaw out = app::LawForState(state, given, &from);
  if (description) {
    const char* source = from == app::LawSource::kLawLine     ? "the state's law"
                         : from == app::LawSource::kProvenance ? "the state's provenance"
                                                                : "the defaults";
    *description = out.Describe() + ", " + (given.Any() ? "keywords, the rest from " : "from ") + source;
  }
  return out;
}


py::tuple Result(State state, nlohmann::json summary, const PyReporter& reporter) {
  summary["stopped"] = reporter.stopped();
  summary["progress_calls"] = reporter.calls();
  return py::make_tuple(py::cast(std::move(state)), JsonToPy(summary));
}

// ---------------------------------------------------------------- generate
py::tuple Generate(const py::kwargs& kwargs) {
  // apps/generate.cpp RunGenerate, the function behind `jampack generate`: the keywords fill its
  // GenerateArgs as the flags do (checkpoint=FILE, checkpoint_every=S, resume=FILE included).
  Kw kw("generate", kwargs);
  if (kw.Has("resume")) {
    // As --resume: the options (and the provenance) come from the checkpoint.
    for (const auto& item : kwargs) {
      const std::string key = py::str(item.first);
      if (key != "resume" && key != "out" && key != "checkpoint" && key != "checkpoint_every" && key != "callback")
        throw Error("generate(resume=...): the options come from the checkpoint: " + key +
                    " cannot be given (only out, checkpoint, checkpoint_every, callback)");
    }
  } else if (!kw.Has("n") && !kw.Has("from_state")) {
    throw Error("generate(): give n (the number of spheres), from_state, or resume (a checkpoint file)");
  }
  app::GenerateArgs a;
  const bool from = kw.Has("from_state");
  a.n_given = kw.Has("n");
  a.n = kw.Int("n", 0);
  const std::optional<double> phi_kw = kw.OptDouble("phi"), p_kw = kw.OptDouble("pressure"),
                              szz_kw = kw.OptDouble("sigma_zz");
  a.jam = kw.Bool("jam", false);
  a.hard_only = kw.Bool("hard_sphere_only", false);
  a.phi_tol = kw.Double("phi_tol", 1e-6);
  a.rate = kw.Double("rate", 1e-2);
  const long long seed_ll = kw.Int("seed", 1);
  if (seed_ll < 0) throw Error("--seed must be >= 0 (got " + std::to_string(seed_ll) + ")");
  a.seed = static_cast<std::uint64_t>(seed_ll);
  a.size_dist = kw.Str("size_dist", "mono");
  a.radius = kw.Double("radius", 1e-4);
  a.radii_file = kw.Str("radii_file", "");
  a.initial_phi = kw.Double("initial_phi", 0.2);
  a.jam_pressure = kw.Double("jam_pressure", 0.0);  // 0: automatic, as the CLI
  a.max_events = kw.Int("max_events", 0);
  a.max_seconds = kw.Double("max_seconds", 0.0);
  a.max_time = kw.Double("max_time", 0.0);
  a.gap_tol = kw.Double("gap_tol", 0.0);
  a.slowdown_pressure = kw.Double("slowdown_pressure", 0.0);
  a.slowdown_exponent = kw.Double("slowdown_exponent", 0.5);
  a.slowdown_floor = kw.Double("slowdown_floor", 0.01);
  a.slowdown_end = kw.Double("slowdown_end", 0.0);
  // friction: one coefficient, or a sequence (each from the same hard-sphere packing; give out=DIR)
  a.friction_given = kw.Has("friction");
  if (a.friction_given) {
    const py::object f = kw.Get("friction");
    a.friction = py::isinstance<py::sequence>(f) && !py::isinstance<py::str>(f)
                     ? kw.Doubles("friction")
                     : std::vector<double>{*kw.OptDouble("friction")};
    if (a.friction.empty()) throw Error("--friction: give a coefficient or a non-empty list");
  }
  a.friction_start_phi_given = kw.Has("friction_start_phi");
  a.friction_start_phi = kw.Double("friction_start_phi", 0.55);
  a.soft = SoftFromKw(kw, &a.force_tol_given);
  a.output = kw.Str("out", "");
  // --checkpoint FILE, --checkpoint-every S, --resume FILE
  a.checkpoint = kw.Str("checkpoint", "");
  a.checkpoint_every = kw.Double("checkpoint_every", a.checkpoint_every);
  a.resume = kw.Str("resume", "");
  py::object callback = kw.Get("callback");
  if (from) {
    a.from_state = &kw.Get("from_state").cast<const State&>();
    a.from = "from_state";
  }
  kw.CheckAllUsed();
  if (!callback.is_none() && !PyCallable_Check(callback.ptr())) throw py::type_error("generate(): callback must be callable");
  // The flags' own checks (RequirePositiveIfGiven), then the command's (ValidateGenerate).
  a.phi = PositiveIfGiven(phi_kw, "--phi", "");
  a.pressure = PositiveIfGiven(p_kw, "--pressure", "Pa");
  a.sigma_zz = PositiveIfGiven(szz_kw, "--sigma-zz", "Pa");
  app::ValidateGenerate(a);
  a.provenance = PythonProvenance(kw);
  PyReporter reporter(callback);
  a.reporter = &reporter;
  a.stopped = [&reporter] { return reporter.stopped(); };
  app::GenerateResult r = Released(reporter, [&] { return app::RunGenerate(a); });
  return Result(std::move(r.state), std::move(r.summary), reporter);
}

// ---------------------------------------------------------------- compress

py::tuple Compress(const State& input, const py::kwargs& kwargs) {
  // apps/compress.cpp RunCompress, the function behind `jampack compress`: the keywords fill its
  // CompressArgs as the flags do (out is -o: a file, or the directory of a sigma_zz ramp).
  Kw kw("compress", kwargs);
  app::CompressArgs a;
  // sigma_zz: one target, or a list (with friction: the ramp of compress --friction MU
  // --sigma-zz S1,S2,... into the directory `out`)
  std::vector<double> szz_list;
  {
    py::object o = kw.Get("sigma_zz");
    if (!o.is_none() && !py::isinstance<py::str>(o) && py::isinstance<py::sequence>(o)) szz_list = kw.Doubles("sigma_zz");
  }
  const std::optional<double> phi_kw = kw.OptDouble("phi"), p_kw = kw.OptDouble("pressure"),
                              szz_kw = szz_list.empty() ? kw.OptDouble("sigma_zz") : std::optional<double>(szz_list.front());
  a.output = kw.Str("out", "");
  a.locate = kw.Bool("phi_c", false);
  a.phi_tol = kw.Double("phi_tol", 1e-6);
  a.friction = kw.Double("friction", 0.0);
  a.shear = kw.Str("shear", "");
  a.shear_steps = static_cast<int>(kw.Int("shear_steps", 1));
  a.soft = SoftFromKw(kw, &a.force_tol_given);
  // --checkpoint DIR, --checkpoint-every S, --resume
  a.checkpoint = kw.Str("checkpoint", "");
  a.checkpoint_every_given = kw.Has("checkpoint_every");
  a.checkpoint_every = kw.Double("checkpoint_every", a.checkpoint_every);
  a.resume = kw.Bool("resume", false);
  py::object callback = kw.Get("callback");
  kw.CheckAllUsed();
  if (!callback.is_none() && !PyCallable_Check(callback.ptr())) throw py::type_error("compress(): callback must be callable");
  // The flags' own checks (RequirePositiveIfGiven), then RunCompress's.
  a.phi = PositiveIfGiven(phi_kw, "--phi", "");
  a.pressure = PositiveIfGiven(p_kw, "--pressure", "Pa");
  for (double v : szz_list) PositiveIfGiven(v, "--sigma-zz", "Pa");
  a.sigma_zz = PositiveIfGiven(szz_kw, "--sigma-zz", "Pa");
  a.sigma_zz_list = szz_list.empty() && a.sigma_zz > 0.0 ? std::vector<double>{a.sigma_zz} : szz_list;
  a.input = "state";
  a.input_state = &input;
  a.provenance = PythonProvenance(kw);
  PyReporter reporter(callback);
  a.reporter = &reporter;
  a.stopped = [&reporter] { return reporter.stopped(); };
  app::CompressResult r = Released(reporter, [&] { return app::RunCompress(a); });
  return Result(std::move(r.state), std::move(r.summary), reporter);
}

// ---------------------------------------------------------------- moduli
py::dict ShearDict(const ShearComponents& c) {
  py::dict d;
  d["yz"] = c.yz;
  d["xz"] = c.xz;
  d["xy"] = c.xy;
  d["xx_yy"] = c.xx_yy;
  d["yy_zz"] = c.yy_zz;
  d["xx_zz"] = c.xx_zz;
  return d;
}

py::dict Moduli(const State& state, const py::kwargs& kwargs) {
  Kw kw("moduli", kwargs);
  const double max_residual = kw.Double("max_residual", 1e-6);
  const bool force = kw.Bool("force", false);
  const std::string solver = kw.Str("solver", "cholmod");
  const long long min_contacts = kw.Int("min_contacts", -1);
  const double regularization = kw.Double("regularization", 1e-10);
  const double rigidity_tol = kw.Double("rigidity_tol", 1e-6);
  const std::optional<double> friction = kw.OptDouble("friction");
  const long long modes = kw.Int("modes", 20);
  const bool dos = kw.Bool("dos", false);
  SpectrumOptions sp;
  sp.density = kw.Double("density", sp.density);
  sp.bins = static_cast<int>(kw.Int("dos_bins", sp.bins));
  std::string law_text;
  const ContactLaw law = LawForState(kw, state, &law_text);
  kw.CheckAllUsed();
  const LowestModesOptions mo = app::ModesOptions(modes, static_cast<int>(min_contacts));
  // apps/cmd_moduli.cpp RunModuli (without --dos): app::ComputeStateModuli, app::StateLowestModes
  app::StateModuliRequest request;
  ModuliOptions& o = request.options;
  o.solver = SolverFromName(solver);
  o.max_residual = max_residual;
  o.regularization = regularization;
  o.rigidity_tolerance = rigidity_tol;
  std::string why;
  if (!o.IsValid(&why)) throw Error(why);
  request.min_contacts = static_cast<int>(min_contacts);
  request.force = force;
  request.friction_given = friction.has_value();
  request.friction = friction.value_or(0.0);
  request.keep_factor = modes > 0;  // the modes reuse the moduli's factorisation
  sp.min_contacts = o.min_contacts;
  if (dos && !sp.IsValid(&why)) throw Error("--dos: " + why);
  const bool frictional_input = friction.has_value() || HasTangentialForces(state);
  if (dos && frictional_input)
    throw Error("--dos: the vibrational density of states is computed for frictionless states only");
  app::StateModuliResult res;
  const State state_copy = state;  // (another Python thread may change `state` while the GIL is released)
  {
    py::gil_scoped_release nogil;
    res = app::ComputeStateModuli(request, state_copy, law, law_text, "state");
  }
  LowestModesSummary lm;
  if (modes > 0) {
    py::gil_scoped_release nogil;
    lm = app::StateLowestModes(res, mo, state_copy.packing.size());
  }
  VibrationalSpectrum spectrum;
  if (dos) {
    py::gil_scoped_release nogil;
    spectrum = ComputeVibrationalSpectrum(sp, res.contacts, state_copy.packing.radius);
  }
  const ModuliSummary& s = res.summary;
  const JammingVerdict& verdict = res.verdict;
  const double residual = res.residual;
  law_text = res.law_text;
  py::dict d;
  d["K"] = s.bulk;
  d["G"] = s.shear;
  d["K_affine"] = s.bulk_affine;
  d["G_affine"] = s.shear_affine;
  d["G_over_K"] = s.g_over_k;
  d["G_over_K_affine"] = s.g_over_k_affine;
  d["C"] = Mat6Copy(s.c_relaxed);
  d["C_affine"] = Mat6Copy(s.c_affine);
  d["C_born"] = Mat6Copy(s.c_born);
  d["shear_components"] = ShearDict(s.shear_components);
  d["shear_components_affine"] = ShearDict(s.shear_components_affine);
  d["pressure"] = s.pressure;
  d["stress"] = MatCopy(s.stress);
  d["phi"] = s.phi;
  d["volume"] = s.volume;
  d["n"] = s.n;
  d["n_rattlers"] = s.n_rattlers;
  d["contacts"] = s.contacts;
  d["contacts_nonrattler"] = s.contacts_nonrattler;
  d["z_nonrattler"] = s.z_nonrattler;
  d["residual"] = s.residual;
  d["forced"] = residual > max_residual;
  d["frictional"] = s.frictional;
  d["friction"] = s.frictional ? py::object(py::float_(s.friction)) : py::object(py::none());
  d["sliding"] = s.sliding;
  d["z_iso_generalised"] = s.frictional ? py::object(py::float_(s.z_iso_generalised)) : py::object(py::none());
  d["positive_definite"] = s.positive_definite;
  d["regularized"] = s.regularized;
  d["rigid"] = s.rigid;
  d["min_eigenvalue"] = s.min_eigenvalue;
  d["max_eigenvalue"] = s.max_eigenvalue;
  d["emt_available"] = s.emt_available;
  d["K_emt"] = s.emt_available ? py::object(py::float_(s.bulk_emt)) : py::object(py::none());
  d["G_emt"] = s.emt_available ? py::object(py::float_(s.shear_emt)) : py::object(py::none());
  d["G_emt_noslip"] = s.emt_available ? py::object(py::float_(s.shear_emt_noslip)) : py::object(py::none());
  d["solver"] = s.solver;
  d["modes"] = modes > 0 ? JsonToPy(ModesJson(lm)) : py::object(py::none());
  if (dos) {  // moduli --dos: the table as arrays, and the figures of its JSON
    const std::size_t b = spectrum.dos.size();
    py::array_t<double> lo(b), hi(b), dd(b), om(spectrum.omega.size());
    auto wl = lo.mutable_unchecked<1>(), wh = hi.mutable_unchecked<1>(), wd = dd.mutable_unchecked<1>(),
         wo = om.mutable_unchecked<1>();
    for (std::size_t k = 0; k < b; ++k) {
      wl(k) = spectrum.bin_edges[k];
      wh(k) = spectrum.bin_edges[k + 1];
      wd(k) = spectrum.dos[k];
    }
    for (std::size_t k = 0; k < spectrum.omega.size(); ++k) wo(k) = spectrum.omega[k];
    py::dict v = JsonToPy(SpectrumJson(spectrum, sp.density));
    v["omega_lo"] = lo;
    v["omega_hi"] = hi;
    v["D"] = dd;
    v["omega"] = om;
    d["dos"] = v;
  } else {
    d["dos"] = py::none();
  }
  if (s.frictional) {
    d["solve_iterations"] = s.solve_iterations;
    d["free_spins"] = s.free_spins;
    d["solve_residual"] = s.solve_residual;
  }
  d["message"] = s.message;
  d["law"] = law_text;
  d["verdict"] = verdict.line;
  d["jammed"] = verdict.jammed;
  d["final_state"] = JsonToPy(VerdictJson(verdict));
  d["wall_seconds"] = s.wall_seconds;
  return d;
}

// ---------------------------------------------------------------- contact forces
// ---------------------------------------------------------------- dem
// The DEM flags of dem and dem_protocol (apps/dem_args.h DemArgs::AddTo) under their names;
// --servo-pressure checked as the CLI does.
void DemFromKw(Kw& kw, app::DemArgs& a) {
  a.steps = kw.Int("steps", a.steps);
  a.dt = kw.Double("dt", a.dt);
  a.restitution = kw.Double("restitution", a.restitution);
  a.damping = kw.Str("damping_model", a.damping);
  a.tangential_damping = kw.Double("tangential_damping", a.tangential_damping);
  a.global_damping = kw.Double("global_damping", a.global_damping);
  a.spin_damping_ratio = kw.Double("spin_damping_ratio", a.spin_damping_ratio);
  a.strain_rate = kw.Doubles("strain_rate");
  a.servo_stress = kw.Doubles("servo_stress");
  a.servo_rate = kw.Double("servo_rate", a.servo_rate);
  a.servo_gain = kw.Double("servo_gain", a.servo_gain);
  a.lever = kw.Str("lever", a.lever);
  a.affine_tangential = kw.Bool("affine_tangential", a.affine_tangential);
  a.skin = kw.Double("skin", a.skin);
  a.friction = kw.Double("friction", a.friction);
  a.threads = static_cast<int>(kw.Int("threads", a.threads));
  a.force = kw.Bool("force", a.force);
  a.shear_modulus = kw.Double("shear_modulus", a.shear_modulus);
  a.poisson = kw.Double("poisson", a.poisson);
  a.density = kw.Double("density", a.density);
  a.servo_pressure = PositiveIfGiven(kw.OptDouble("servo_pressure"), "--servo-pressure", "Pa");
}

// apps/cmd_dem.cpp RunDemCommand without files (no --dump, --checkpoint, --resume, --protocol):
// the DEM options under the flags' names, the same summary, verdict and output header.
py::tuple Dem(const State& input, const py::kwargs& kwargs) {
  Kw kw("dem", kwargs);
  app::DemArgs a;
  DemFromKw(kw, a);
  py::object callback = kw.Get("callback");
  kw.CheckAllUsed();
  if (!callback.is_none() && !PyCallable_Check(callback.ptr())) throw py::type_error("dem(): callback must be callable");
  const DemOptions o = a.Options();  // validated, the CLI's messages
  const Material mat = a.OwnMaterial();
  const nlohmann::json provenance = PythonProvenance(kw);
  PyReporter reporter(callback);
  State state = input;
  const DemSummary s = Released(reporter, [&] { return RunDem(o, mat, state, &reporter); });
  nlohmann::json js = DemSummaryJson(s, state);
  state.meta["provenance"] = provenance;
  state.meta["options"] = a.OutputOptions(mat);
  state.meta["dem"]["summary"] = app::WithoutTimings(js);
  const bool failed = s.termination == Termination::kFailure;
  js["failed"] = failed;
  if (failed) throw Error("dem failed: " + s.message);
  if (!reporter.stopped()) AddVerdict(js, Released(reporter, [&] { return app::DemVerdict(state, mat, a.friction); }));
  return Result(std::move(state), js, reporter);
}

py::dict ContactForces(const State& state, const py::kwargs& kwargs) {
  Kw kw("contact_forces", kwargs);
  std::string law_text;
  const ContactLaw law = LawForState(kw, state, &law_text);
  kw.CheckAllUsed();
  std::vector<PairContact> c;
  const State state_copy = state;  // (another Python thread may change `state` while the GIL is released)
  {
    py::gil_scoped_release nogil;
    c = StateContactForces(state_copy, law);
  }
  const std::size_t m = c.size();
  py::array_t<std::int64_t> i(m), j(m);
  py::array_t<double> overlap(m), fn(m), k(m);
  py::array_t<double> branch({py::ssize_t(m), py::ssize_t(3)}), shift({py::ssize_t(m), py::ssize_t(3)}),
      ft({py::ssize_t(m), py::ssize_t(3)});
  auto wi = i.mutable_unchecked<1>(), wj = j.mutable_unchecked<1>();
  auto wo = overlap.mutable_unchecked<1>(), wf = fn.mutable_unchecked<1>(), wk = k.mutable_unchecked<1>();
  auto wb = branch.mutable_unchecked<2>(), ws = shift.mutable_unchecked<2>(), wt = ft.mutable_unchecked<2>();
  for (std::size_t q = 0; q < m; ++q) {
    wi(q) = static_cast<std::int64_t>(c[q].i);
    wj(q) = static_cast<std::int64_t>(c[q].j);
    wo(q) = c[q].overlap;
    wf(q) = c[q].normal_force;
    wk(q) = c[q].stiffness;
    for (int a = 0; a < 3; ++a) {
      wb(q, a) = c[q].branch(a);
      ws(q, a) = c[q].shift(a);
      wt(q, a) = c[q].tangential(a);
    }
  }
  py::dict d;
  d["i"] = i;
  d["j"] = j;
  d["branch"] = branch;
  d["shift"] = shift;
  d["overlap"] = overlap;
  d["f_n"] = fn;
  d["f_t"] = ft;
  d["stiffness"] = k;
  d["law"] = law_text;
  return d;
}

// ---------------------------------------------------------------- analyze
// The analysis flags of analyze and report (apps/analyze.h AnalyzeArgs::AddTo) but the law.
void AnalysisFromKw(Kw& kw, app::AnalyzeArgs& a, bool selection) {
  if (selection) {
    a.forces = kw.Bool("forces", a.forces);
    a.chains = kw.Bool("chains", a.chains);
    a.gr = kw.Bool("gr", a.gr);
    a.sk = kw.Bool("sk", a.sk);
    a.order = kw.Bool("order", a.order);
  }
  a.axis = kw.Str("axis", a.axis);
  a.chain_options.layer = kw.Double("layer", a.chain_options.layer);
  a.force_stats.linear_bins = static_cast<int>(kw.Int("bins", a.force_stats.linear_bins));
  a.force_stats.linear_max = kw.Double("fmax", a.force_stats.linear_max);
  a.force_stats.log_bins = static_cast<int>(kw.Int("log_bins", a.force_stats.log_bins));
  a.force_stats.tail_from = kw.Double("tail_from", a.force_stats.tail_from);
  a.gr_options.bin_width = kw.Double("gr_bin", a.gr_options.bin_width);
  a.gr_rmax_given = kw.Has("gr_rmax");
  a.gr_options.r_max = kw.Double("gr_rmax", a.gr_options.r_max);
  a.sk_options.grid = static_cast<int>(kw.Int("sk_grid", a.sk_options.grid));
  a.sk_options.k_max = kw.Double("sk_kmax", a.sk_options.k_max);
  a.sk_window = kw.Str("sk_window", a.sk_window);
  a.bond_cutoff = kw.Double("bond_cutoff", a.bond_cutoff);
}

// apps/analyze.cpp AnalyzeState, the function behind `jampack analyze STATE -o DIR`: the same
// options under the flags' names, the same tables in `dir` and the same analysis.json (returned
// as a dict). The Python wrapper reads the tables back as arrays.
py::object Analyze(const State& state, const std::string& dir, const py::kwargs& kwargs) {
  Kw kw("analyze", kwargs);
  app::AnalyzeArgs a;
  AnalysisFromKw(kw, a, true);
  std::string law_text;
  a.law_override = LawForState(kw, state, &law_text);
  a.law_description = law_text;
  kw.CheckAllUsed();
  a.provenance = PythonProvenance(kw);
  app::CheckOutputDirectory("out", dir);
  const State state_copy = state;
  nlohmann::json j;
  {
    py::gil_scoped_release nogil;
    j = app::AnalyzeState(state_copy, "python State", a, dir);
  }
  return JsonToPy(j);
}

// ---------------------------------------------------------------- sweep
// A ladder FROM:TO:STEPS given as that string or as a (from, to, steps) sequence.
std::string LadderKw(Kw& kw, const char* name) {
  py::object o = kw.Get(name);
  if (o.is_none()) return "";
  if (py::isinstance<py::str>(o)) return o.cast<std::string>();
  if (!py::isinstance<py::sequence>(o) || py::len(o) != 3)
    throw py::type_error(std::string("sweep(): ") + name + " must be 'FROM:TO:STEPS' or (from, to, steps)");
  py::sequence s = o.cast<py::sequence>();
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.17g:%.17g:%lld", s[0].cast<double>(), s[1].cast<double>(), s[2].cast<long long>());
  return buf;
}

// apps/sweep.cpp RunSweep, the function behind `jampack sweep [STATE] -o OUT`: the flags under
// their names, the same directory (states, sweep.csv, sweep.json, moduli.csv, ensembles,
// --resume) and the same summary (returned).
py::object Sweep(const std::string& out, py::object state, const py::kwargs& kwargs) {
  Kw kw("sweep", kwargs);
  app::SweepArgs a;
  a.n = kw.Int("n", a.n);
  {
    py::object s = kw.Get("seeds");
    if (py::isinstance<py::int_>(s) && !py::isinstance<py::bool_>(s)) {
      a.seeds = std::to_string(s.cast<long long>());
    } else if (py::isinstance<py::str>(s)) {
      a.seeds = s.cast<std::string>();
    } else if (!s.is_none()) {
      if (!py::isinstance<py::sequence>(s)) throw py::type_error("sweep(): seeds must be an int, 'A..B' or a list of ints");
      a.seeds.clear();
      for (py::handle x : s.cast<py::sequence>()) {
        if (py::isinstance<py::bool_>(x) || !py::isinstance<py::int_>(x))
          throw py::type_error("sweep(): seeds must be an int, 'A..B' or a list of ints");
        a.seeds += (a.seeds.empty() ? "" : ",") + std::to_string(x.cast<long long>());
      }
    }
  }
  a.threads = static_cast<int>(kw.Int("threads", a.threads));
  a.rate = kw.Double("rate", a.rate);
  a.size_dist = kw.Str("size_dist", a.size_dist);
  a.radius = kw.Double("radius", a.radius);
  a.initial_phi = kw.Double("initial_phi", a.initial_phi);
  const bool max_step_given = kw.Has("max_step");
  bool force_tol_given = false;
  a.soft = SoftFromKw(kw, &force_tol_given);
  if (!max_step_given) a.soft.max_step = 0.05;  // (the command's default: one affine step per rung)
  a.force_tol_given = force_tol_given;
  if (kw.Has("dphi") && kw.Has("pressures")) throw Error("sweep(): give dphi or pressures, not both");
  const std::string dphi = LadderKw(kw, "dphi");
  if (!dphi.empty()) a.dphi = dphi;
  a.pressures = LadderKw(kw, "pressures");
  a.no_locate = kw.Bool("no_locate", a.no_locate);
  a.no_fire_retry = kw.Bool("no_fire_retry", a.no_fire_retry);
  a.phi_tol = kw.Double("phi_tol", a.phi_tol);
  a.bootstrap = static_cast<int>(kw.Int("bootstrap", a.bootstrap));
  a.no_states = kw.Bool("no_states", a.no_states);
  a.moduli = kw.Bool("moduli", a.moduli);
  a.resume = kw.Bool("resume", a.resume);
  a.overwrite = kw.Bool("overwrite", a.overwrite);
  const std::optional<double> mu = kw.OptDouble("friction");
  a.friction_given = mu.has_value();
  a.friction = mu.value_or(0.0);
  a.friction_start_phi = kw.Double("friction_start_phi", a.friction_start_phi);
  py::object callback = kw.Get("callback");
  kw.CheckAllUsed();
  if (!callback.is_none() && !PyCallable_Check(callback.ptr())) throw py::type_error("sweep(): callback must be callable");
  a.output = out;
  a.provenance = PythonProvenance(kw);
  std::optional<State> input;
  if (!state.is_none()) {
    input = state.cast<State>();  // (a copy: another thread may change the object meanwhile)
    a.input = "python State";
    a.input_state = &*input;
  }
  PyReporter reporter(callback);
  a.reporter = &reporter;
  nlohmann::json summary = Released(reporter, [&] { return app::RunSweep(a); });
  summary["stopped"] = reporter.stopped();
  return JsonToPy(summary);
}

// ---------------------------------------------------------------- report
// apps/report.cpp RunReport, the function behind `jampack report DIR -o OUT`: the analysis of
// every state of a sweep directory, index.json (returned) and the figures by scripts/report.py.
py::object Report(const std::string& input, const std::string& out, const py::kwargs& kwargs) {
  Kw kw("report", kwargs);
  app::ReportArgs a;
  a.input = input;
  a.output = out;
  AnalysisFromKw(kw, a.analysis, false);
  a.python = kw.Str("python", a.python);
  a.script = kw.Str("script", a.script);
  a.dos = kw.Bool("dos", a.dos);
  a.density = kw.Double("density", a.density);
  kw.CheckAllUsed();  // (no law keywords: each state's law comes from its provenance)
  a.provenance = PythonProvenance(kw);
  nlohmann::json index;
  {
    py::gil_scoped_release nogil;
    index = app::RunReport(a);
  }
  return JsonToPy(index);
}

// ---------------------------------------------------------------- dem protocol
// apps/dem_protocol.cpp RunPaperProtocol, the function behind `jampack dem [STATE] --protocol
// paper -o OUT`: the same options, directory (states, dem.csv, dem.json, checkpoint, dump/)
// and summary (returned), --resume included.
py::object DemProtocol(const std::string& out, py::object state, const py::kwargs& kwargs) {
  Kw kw("dem_protocol", kwargs);
  app::DemCmdArgs a;
  a.protocol = "paper";
  a.output = out;
  DemFromKw(kw, a.dem);
  a.n = kw.Int("n", a.n);
  a.seed = static_cast<std::uint64_t>(kw.Int("seed", static_cast<long long>(a.seed)));
  a.radius = kw.Double("radius", a.radius);
  a.size_dist = kw.Str("size_dist", a.size_dist);
  a.start_phi = kw.Double("start_phi", a.start_phi);
  const std::vector<double> stress = kw.Doubles("stress");
  if (!stress.empty()) a.stress = stress;
  a.strain_per_step = kw.Double("strain_per_step", a.strain_per_step);
  a.jam_pressure = kw.Double("jam_pressure", a.jam_pressure);
  a.stress_tolerance = kw.Double("stress_tol", a.stress_tolerance);
  a.max_steps = kw.Int("max_steps", a.max_steps);
  a.chunk = kw.Int("chunk", a.chunk);
  a.load = kw.Str("load", a.load);
  a.checkpoint_every = kw.Double("checkpoint_every", a.checkpoint_every);
  a.resume = kw.Bool("resume", a.resume);
  a.dump_every = kw.Int("dump_every", a.dump_every);
  py::object callback = kw.Get("callback");
  kw.CheckAllUsed();
  if (!callback.is_none() && !PyCallable_Check(callback.ptr()))
    throw py::type_error("dem_protocol(): callback must be callable");
  a.provenance = PythonProvenance(kw);
  std::optional<State> input;
  if (!state.is_none()) {
    input = state.cast<State>();
    a.input = "python State";
    a.input_state = &*input;
  }
  PyReporter reporter(callback);
  a.reporter = &reporter;
  nlohmann::json js = Released(reporter, [&] { return app::RunPaperProtocol(a); });
  js["stopped"] = reporter.stopped();
  return JsonToPy(js);
}

py::dict ContactsDict(const State& s) {
  const std::size_t m = s.contacts.size();
  py::array_t<std::int64_t> i(m), j(m);
  py::array_t<double> fn(m), shift({py::ssize_t(m), py::ssize_t(3)}), t({py::ssize_t(m), py::ssize_t(3)});
  auto wi = i.mutable_unchecked<1>(), wj = j.mutable_unchecked<1>();
  auto wf = fn.mutable_unchecked<1>();
  auto ws = shift.mutable_unchecked<2>(), wt = t.mutable_unchecked<2>();
  for (std::size_t q = 0; q < m; ++q) {
    const Contact& c = s.contacts[q];
    wi(q) = c.i;
    wj(q) = c.j;
    wf(q) = c.normal_force;
    for (int a = 0; a < 3; ++a) {
      ws(q, a) = c.shift(a);
      wt(q, a) = c.tangential(a);
    }
  }
  py::dict d;
  d["i"] = i;
  d["j"] = j;
  d["shift"] = shift;
  d["normal_force"] = fn;
  d["tangential"] = t;
  return d;
}

const char* kStateDoc = R"doc(A packing and its state, as the library and the .jpk file hold it (SI units).

State(positions, radii, box, *, velocities=None, angular_velocities=None, rotations=None, meta=None,
      law=None)
  positions (N, 3) [m], radii (N,) [m], box: (3, 3) cell matrix [m] whose COLUMNS are the cell
  vectors (or 3 lengths of an orthorhombic box); meta a JSON-able dict; law a contact-law dict
  (see `law`).

Arrays:
  positions, radii, velocities, angular_velocities, rotations: VIEWS (no copy) into the C++
    storage, writable, kept alive by the State (std::vector<Eigen::Vector3d> is N x 3 packed
    doubles). Assigning a new array copies it in place (same N; the storage is never reallocated,
    so views stay valid). velocities/angular_velocities/rotations are None when absent.
  box: a COPY (3, 3) of the cell matrix h (assign to change the cell).
  contacts: a COPY, dict of arrays i, j (int64), shift (M, 3) periodic image of j, normal_force
    (M,) [N], tangential (M, 3) [N] (force on i; the stored contact history).
  meta: a COPY of the header (dict, via JSON); assign a dict to replace it.
  law: the contact law of the stored forces, a dict {kind, shear_modulus_pa, poisson,
    density_kg_m3, friction, epsilon_j, alpha} (SI) or None; set by every soft, frictional and
    DEM stage, written to and read from the .jpk law line.
  phi: sum(4/3 pi r^3) / det(box);  n: number of spheres.
)doc";

}  // namespace

PYBIND11_MODULE(_jampack, m) {
  m.doc() = "jampack: jammed packings of compressible spheres (the C++ library behind the `jampack` command)";
  m.attr("__version__") = kVersion;
  m.attr("git") = kGitDescribe;
  app::Flags().quiet = true;  // the apps' log lines (stderr) are off unless set_log(True)

  static py::exception<Error> error(m, "Error", PyExc_ValueError);
  error.attr("__module__") = "jampack";  // shown as jampack.Error
  error.attr("__doc__") = "A failure the library reports (jampack::Error): its one-line message. A ValueError.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    } catch (const nlohmann::json::exception& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  m.def("set_log", [](bool on) { app::Flags().quiet = !on; }, py::arg("enabled"),
        "Print the command line's log lines (stderr) during stages (default off).");

  py::class_<State>(m, "State", kStateDoc)
      .def(py::init([](py::handle positions, py::handle radii, py::handle box, py::handle velocities,
                       py::handle angular_velocities, py::handle rotations, py::handle meta, py::handle law) {
             State s;
             s.packing.position = ToVec3s(positions, "positions");
             s.packing.radius = ToDoubles(radii, "radii", s.packing.position.size());
             s.packing.box = ToBox(box);
             const std::size_t n = s.packing.size();
             SetOptionalVec3(s.velocity, velocities, n, "velocities");
             SetOptionalVec3(s.angular_velocity, angular_velocities, n, "angular_velocities");
             SetOptionalVec3(s.rotation, rotations, n, "rotations");
             if (!meta.is_none()) s.meta = PyToJson(meta);
             if (!s.meta.is_object()) throw Error("meta must be a dict");
             if (!law.is_none()) s.law = ContactLawFromJson(PyToJson(law));
             std::string why;
             if (!s.IsValid(&why)) throw Error(why);
             return s;
           }),
           py::arg("positions"), py::arg("radii"), py::arg("box"), py::kw_only(), py::arg("velocities") = py::none(),
           py::arg("angular_velocities") = py::none(), py::arg("rotations") = py::none(),
           py::arg("meta") = py::none(), py::arg("law") = py::none())
      .def_property_readonly("n", [](const State& s) { return s.packing.size(); })
      .def_property_readonly("phi", [](const State& s) { return s.packing.PackingFraction(); },
                             "Packing fraction sum(4/3 pi r^3) / det(box)")
      .def_property(
          "positions", [](py::object self) { return Vec3View(self.cast<State&>().packing.position, self); },
          [](State& s, py::handle a) {
            const std::vector<Vec3> v = ToVec3s(a, "positions", s.packing.size());
            std::copy(v.begin(), v.end(), s.packing.position.begin());
          },
          "(N, 3) float64 [m], a view")
      .def_property(
          "radii",
          [](py::object self) {
            std::vector<double>& r = self.cast<State&>().packing.radius;
            return py::array_t<double>({static_cast<py::ssize_t>(r.size())}, {static_cast<py::ssize_t>(sizeof(double))},
                                       r.empty() ? nullptr : r.data(), self);
          },
          [](State& s, py::handle a) {
            const std::vector<double> v = ToDoubles(a, "radii", s.packing.size());
            std::copy(v.begin(), v.end(), s.packing.radius.begin());
          },
          "(N,) float64 [m], a view")
      .def_property(
          "box", [](const State& s) { return MatCopy(s.packing.box.h()); },
          [](State& s, py::handle a) { s.packing.box = ToBox(a); }, "(3, 3) cell matrix h [m], columns = cell vectors; a copy")
      .def_property(
          "velocities",
          [](py::object self) -> py::object {
            State& s = self.cast<State&>();
            return s.velocity.empty() ? py::object(py::none()) : py::object(Vec3View(s.velocity, self));
          },
          [](State& s, py::handle a) { SetOptionalVec3(s.velocity, a, s.packing.size(), "velocities"); },
          "(N, 3) [m/s] view, or None")
      .def_property(
          "angular_velocities",
          [](py::object self) -> py::object {
            State& s = self.cast<State&>();
            return s.angular_velocity.empty() ? py::object(py::none()) : py::object(Vec3View(s.angular_velocity, self));
          },
          [](State& s, py::handle a) { SetOptionalVec3(s.angular_velocity, a, s.packing.size(), "angular_velocities"); },
          "(N, 3) [rad/s] view, or None")
      .def_property(
          "rotations",
          [](py::object self) -> py::object {
            State& s = self.cast<State&>();
            return s.rotation.empty() ? py::object(py::none()) : py::object(Vec3View(s.rotation, self));
          },
          [](State& s, py::handle a) { SetOptionalVec3(s.rotation, a, s.packing.size(), "rotations"); },
          "(N, 3) accumulated rotation vectors [rad] view, or None")
      .def_property_readonly("contacts", &ContactsDict, "The stored contacts (history), a dict of array copies")
      .def_property(
          "meta", [](const State& s) { return JsonToPy(s.meta); },
          [](State& s, py::handle d) {
            nlohmann::json j = PyToJson(d);
            if (!j.is_object()) throw Error("meta must be a dict");
            s.meta = std::move(j);
          },
          "The header (provenance, options, stage summaries): a dict copy")
      .def_property(
          "law", [](const State& s) -> py::object { return s.law ? JsonToPy(ToJson(*s.law)) : py::object(py::none()); },
          [](State& s, py::handle d) {
            if (d.is_none())
              s.law.reset();
            else
              s.law = ContactLawFromJson(PyToJson(d));
          },
          "The contact law of the stored forces (the .jpk law line), a dict {kind: 'hertz' or 'harmonic', "
          "shear_modulus_pa, poisson, density_kg_m3, friction, epsilon_j, alpha} or None (hard spheres, "
          "or a file that does not record it); set it with such a dict or None")
      .def("write", [](const State& s, const std::string& path) { WriteState(s, path, FormatFromPath(path)); },
           py::arg("path"),
           "Write the state: format from the extension as `jampack ... -o PATH` (.jpk native bit-exact, .xyz, "
           ".data, .dump)")
      .def("copy", [](const State& s) { return State(s); })
      .def("__copy__", [](const State& s) { return State(s); })
      .def("__deepcopy__", [](const State& s, py::handle) { return State(s); }, py::arg("memo"))
      .def("__repr__", [](const State& s) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "<jampack.State n=%zu phi=%.6f contacts=%zu>", s.packing.size(),
                      s.packing.size() ? s.packing.PackingFraction() : 0.0, s.contacts.size());
        return std::string(buf);
      });

  m.def("read", [](const std::string& path) { return ReadAnyState(path); }, py::arg("path"),
        "Read a state file (.jpk, .xyz, .data, .dump, x y z r table), as the commands read their input.");
  m.def("generate", &Generate, "See jampack.generate (python/jampack/__init__.py).");
  m.def("compress", &Compress, py::arg("state"), "See jampack.compress.");
  m.def("moduli", &Moduli, py::arg("state"), "See jampack.moduli.");
  m.def("contact_forces", &ContactForces, py::arg("state"), "See jampack.contact_forces.");
  m.def("dem", &Dem, py::arg("state"), "See jampack.dem.");
  m.def("analyze", &Analyze, py::arg("state"), py::arg("out"), "See jampack.analyze.");
  m.def("sweep", &Sweep, py::arg("out"), py::arg("state") = py::none(), "See jampack.sweep.");
  m.def("report", &Report, py::arg("input"), py::arg("out"), "See jampack.report.");
  m.def("dem_protocol", &DemProtocol, py::arg("out"), py::arg("state") = py::none(), "See jampack.dem_protocol.");
}
