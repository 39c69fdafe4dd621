// Micro-benchmark of the soft stage's force loop (soft/force_field.h): one evaluation (energy,
// forces, virial, convergence figures) of a jammed Hertz packing compressed affinely by 0.5 % in
// length. The packings are state files named in JAMPACK_FF_STATES (comma-separated, e.g. the
// N = 10^3 and 10^4 packings of bench/minimizer_vs_lammps.sh); without it, a random glass of
// N = 10^3 and one of 10^4 (a gas at phi 0.3 scaled to phi 0.66, then minimised: slow to set up).
// Usage: JAMPACK_FF_STATES=a.jpk,b.jpk build/bench/force_field [--benchmark_repetitions=5]
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/io/state_file.h"
#include "jampack/soft/force_field.h"
#include "jampack/soft/minimizer.h"
#include "jampack/soft/protocols.h"

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace jampack;

std::vector<Packing> Packings() {
  std::vector<Packing> out;
  if (const char* env = std::getenv("JAMPACK_FF_STATES")) {
    std::stringstream ss(env);
    std::string path;
    while (std::getline(ss, path, ','))
      if (!path.empty()) out.push_back(ReadStateFile(path).packing);
  } else if (const char* gas = std::getenv("JAMPACK_FF_GAS")) {  // quick: unrelaxed gases scaled to phi 0.645
    std::stringstream ss(gas);
    std::string n;
    while (std::getline(ss, n, ',')) {
      State st = MakeRandomGas(std::vector<double>(std::stoul(n), 1e-4), 0.3, 1);
      ScaleToPhi(st.packing, 0.645);
      out.push_back(st.packing);
    }
  } else {
    for (std::size_t n : {1000, 10000}) {
      State st = MakeRandomGas(std::vector<double>(n, 1e-4), 0.3, 1);
      ScaleToPhi(st.packing, 0.66);
      MinimizerOptions o;
      o.method = MinimizerOptions::Method::kLbfgs;
      Minimize(o, ContactLaw(), st.packing);
      out.push_back(st.packing);
    }
  }
  for (Packing& p : out) {  // compress by 0.5 % in length (more contacts, none lost)
    const Vec3 L = p.box.Lengths() * 0.995;
    for (Vec3& x : p.position) x *= 0.995;
    p.box = Box::Orthorhombic(L[0], L[1], L[2]);
  }
  return out;
}

const std::vector<Packing>& Cached() {
  static const std::vector<Packing> p = Packings();
  return p;
}

void BM_Evaluate(benchmark::State& state) {
  const Packing& p = Cached().at(std::size_t(state.range(0)));
  const SoftForceField ff(p, ContactLaw(), 0.3 * p.MeanRadius(), int(state.range(1)));
  std::vector<double> q(3 * p.size()), f(3 * p.size());
  ff.Gather(p.position, q.data());
  ForceFieldResult r;
  for (auto _ : state) {
    ff.Evaluate(q.data(), f.data(), &r);
    benchmark::DoNotOptimize(f.data());
  }
  state.counters["N"] = double(p.size());
  state.counters["pairs"] = double(ff.list_size());
  state.counters["contacts"] = double(r.contacts);
  state.counters["ns_per_pair"] =
      benchmark::Counter(double(ff.list_size()) * 1e-9, benchmark::Counter::kIsIterationInvariantRate |
                                                            benchmark::Counter::kInvert);
}

void Args(benchmark::internal::Benchmark* b) {
  for (std::size_t k = 0; k < Cached().size(); ++k) b->Args({long(k), 1});
}

}  // namespace

BENCHMARK(BM_Evaluate)->Apply(Args)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
