// Timings of the structure analyses (analysis/structure.h) for docs/benchmarks.md, one thread:
//   build/bench/structure --benchmark_counters_tabular=true
// Input: an ideal gas of N = 1e5 equal spheres at the number density of a jammed packing,
// rho d^3 = 6 phi / pi with phi = 0.64 (the pair count within 3 d, which sets the cost of g(r),
// is the same; generating a jammed N = 1e5 packing would take far longer than the analysis).
#include "jampack/analysis/structure.h"
#include "jampack/core/rng.h"

#include <benchmark/benchmark.h>

#include <cmath>

namespace {

jampack::Packing DenseIdealGas(std::size_t n, std::uint64_t seed) {
  const double R = 1e-4, phi = 0.64;
  const double L = std::cbrt(n * 4.0 / 3.0 * M_PI * R * R * R / phi);
  jampack::Packing p;
  p.box = jampack::Box::Cubic(L);
  jampack::Rng rng(seed);
  for (std::size_t i = 0; i < n; ++i) {
    p.position.emplace_back(rng.Uniform(0, L), rng.Uniform(0, L), rng.Uniform(0, L));
    p.radius.push_back(R);
  }
  return p;
}

// g(r) with the defaults: bins of 0.002 d up to 3 d (1500 bins, ~140 neighbours per particle).
void BM_RadialDistribution(benchmark::State& state) {
  const jampack::Packing p = DenseIdealGas(static_cast<std::size_t>(state.range(0)), 1);
  for (auto _ : state) {
    jampack::RadialDistribution g = jampack::ComputeRadialDistribution(p);
    benchmark::DoNotOptimize(g.g.data());
  }
  state.counters["N"] = static_cast<double>(p.size());
}
BENCHMARK(BM_RadialDistribution)->Arg(10000)->Arg(100000)->Unit(benchmark::kSecond)->Iterations(3);

// S(k), both routes: direct sum to the default k_max = 10 (2 pi / L) and FFT on an M^3 grid.
// fft_s is the FFT route alone (assignment, transform, deconvolution, binning).
void BM_StructureFactor(benchmark::State& state) {
  const jampack::Packing p = DenseIdealGas(100000, 2);
  jampack::StructureFactorOptions o;
  o.grid = static_cast<int>(state.range(0));
  o.fft = state.range(1) != 0;
  double fft = 0;
  for (auto _ : state) {
    jampack::StructureFactor s = jampack::ComputeStructureFactor(p, o);
    benchmark::DoNotOptimize(s.direct.s.data());
    fft += s.fft_seconds;
  }
  state.counters["N"] = static_cast<double>(p.size());
  state.counters["fft_s"] = fft / static_cast<double>(state.iterations());
}
BENCHMARK(BM_StructureFactor)
    ->Args({128, 0})  // direct route alone
    ->Args({128, 1})
    ->Args({256, 1})
    ->Unit(benchmark::kSecond)
    ->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
