#pragma once
// The layout of a `jampack sweep -o DIR` directory, read by `convert --to vtk` and `report`:
// one packing is DIR/{jammed.jpk, step-KK.jpk, sweep.csv, sweep.json}; an ensemble is
// DIR/seed-NNNN/ with one such packing each. A `jampack dem --protocol paper -o DIR` run is
// DIR/{dem.json, jammed.jpk, target-KK.jpk, ...}.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

namespace jampack::app {

// The states of one sweep directory in ladder order: jammed.jpk, then step-*.jpk by name.
inline std::vector<std::filesystem::path> SweepStates(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> steps;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && name.rfind("step-", 0) == 0 && e.path().extension() == ".jpk") steps.push_back(e.path());
  }
  std::sort(steps.begin(), steps.end());
  if (std::filesystem::is_regular_file(dir / "jammed.jpk")) steps.insert(steps.begin(), dir / "jammed.jpk");
  return steps;
}

// A `jampack dem --protocol paper -o DIR` directory: dem.json and target-KK.jpk states.
inline bool IsDemRun(const std::filesystem::path& dir) { return std::filesystem::exists(dir / "dem.json"); }

// The states of a DEM protocol run in order: jammed.jpk, then target-KK.jpk.
inline std::vector<std::filesystem::path> DemStates(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && name.rfind("target-", 0) == 0 && e.path().extension() == ".jpk") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  if (std::filesystem::is_regular_file(dir / "jammed.jpk")) out.insert(out.begin(), dir / "jammed.jpk");
  return out;
}

// The states of a sweep or DEM protocol directory, in order.
inline std::vector<std::filesystem::path> DirectoryStates(const std::filesystem::path& dir) {
  return IsDemRun(dir) ? DemStates(dir) : SweepStates(dir);
}

// The seed-* subdirectories of an ensemble directory, sorted (empty for a single packing).
inline std::vector<std::filesystem::path> EnsembleSeeds(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> seeds;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_directory() && e.path().filename().string().rfind("seed-", 0) == 0) seeds.push_back(e.path());
  std::sort(seeds.begin(), seeds.end());
  return seeds;
}

}  // namespace jampack::app
