#pragma once
// A store of finished minimisations, keyed by everything that determines one: the minimiser
// options that shape the result (not threads or report_every), the contact law and the input
// packing bit for bit. With MinimizerOptions::cache set, Minimize() first looks the key up and,
// on a hit, returns the stored configuration and summary instead of minimising (the same bits:
// a minimisation is deterministic); on a miss it minimises and stores what it returns (runs
// stopped by the Reporter are not stored). Protocols made of many minimisations (compress,
// the jamming point, sweeps) therefore resume at minimisation granularity with no state of
// their own: an interrupted run repeated with the same cache replays the finished
// minimisations and continues with the first unfinished one. Where the entries live is the
// caller's choice (apps: one .jpk file per entry in the --checkpoint directory).
#include "jampack/core/packing.h"
#include "jampack/soft/energy.h"
#include "jampack/soft/minimizer.h"

#include <nlohmann/json.hpp>

#include <cstdint>

namespace jampack {

class MinimizationCache {
 public:
  virtual ~MinimizationCache() = default;
  // On a hit: `packing` (same radii) gets the stored positions and box, `summary` the stored
  // summary, and the result is true. A missing or unusable entry is a miss (false).
  virtual bool Lookup(std::uint64_t key, Packing& packing, MinimizerSummary& summary) = 0;
  virtual void Store(std::uint64_t key, const Packing& packing, const MinimizerSummary& summary) = 0;
};

// FNV-1a (64 bit) of a format tag, the result-shaping options, the law and the packing's
// radii, box and positions (their bits).
std::uint64_t MinimizationKey(const MinimizerOptions& options, const ContactLaw& law, const Packing& packing);

// Every field of a summary, numbers exact (doubles round-trip through the JSON text).
nlohmann::json MinimizerSummaryToJson(const MinimizerSummary& s);
// Inverse of MinimizerSummaryToJson; Error when a field is missing or of the wrong type.
MinimizerSummary MinimizerSummaryFromJson(const nlohmann::json& j);

}  // namespace jampack
