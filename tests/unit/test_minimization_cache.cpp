// The store of finished minimisations (soft/minimization_cache.h), by which compress resumes:
//  - the key covers every input bit and every result-shaping option (one ulp of one coordinate,
//    the force tolerance, the law's modulus change it) and nothing else (threads do not);
//  - a summary survives its JSON text exactly (every field, doubles bit for bit);
//  - a jamming-point bisection (13+ minimisations) interrupted after k finished minimisations
//    and run again with the same store replays those k (k hits, no new minimisation for them)
//    and ends in the uninterrupted run's packing and figures bit for bit.
#include "jampack/soft/minimization_cache.h"

#include "jampack/core/error.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/soft/jamming_point.h"

#include "support/hard_sphere.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace jampack {
namespace {

const double kR = 1e-4;  // [m]

State LsJammed(std::size_t n, std::uint64_t seed) { return testing_support::LsJammed(n, seed, kR); }

struct Killed : std::runtime_error {
  Killed() : std::runtime_error("killed") {}
};

// Entries kept as the files keep them: the packing, and the summary as JSON text. With
// kill_after > 0 the run "dies" (throws) right after that many stores.
class MemoryCache : public MinimizationCache {
 public:
  bool Lookup(std::uint64_t key, Packing& packing, MinimizerSummary& summary) override {
    auto it = entries_.find(key);
    if (it == entries_.end()) return false;
    packing.position = it->second.first.position;
    packing.box = it->second.first.box;
    summary = MinimizerSummaryFromJson(nlohmann::json::parse(it->second.second));
    ++hits;
    return true;
  }
  void Store(std::uint64_t key, const Packing& packing, const MinimizerSummary& summary) override {
    entries_[key] = {packing, MinimizerSummaryToJson(summary).dump()};
    ++stores;
    if (kill_after > 0 && stores == kill_after) throw Killed();
  }
  int hits = 0, stores = 0, kill_after = 0;

 private:
  std::map<std::uint64_t, std::pair<Packing, std::string>> entries_;
};

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST(MinimizationCache, KeyCoversInputBitsAndResultShapingOptionsOnly) {
  const State st = MakeRandomGas(std::vector<double>(64, kR), 0.3, 3);
  const MinimizerOptions o;
  const ContactLaw law;
  const std::uint64_t k = MinimizationKey(o, law, st.packing);
  Packing moved = st.packing;
  moved.position[17][1] = std::nextafter(moved.position[17][1], 1.0);
  EXPECT_NE(MinimizationKey(o, law, moved), k);
  MinimizerOptions tol = o;
  tol.force_tolerance *= 2.0;
  EXPECT_NE(MinimizationKey(tol, law, st.packing), k);
  MinimizerOptions lbfgs = o;  // (the default is FIRE)
  lbfgs.method = MinimizerOptions::Method::kLbfgs;
  EXPECT_NE(MinimizationKey(lbfgs, law, st.packing), k);
  ContactLaw soft = law;
  soft.material.shear_modulus *= 0.5;
  EXPECT_NE(MinimizationKey(o, soft, st.packing), k);
  MinimizerOptions threads = o;
  threads.threads = 2;
  threads.report_every = 7;
  EXPECT_EQ(MinimizationKey(threads, law, st.packing), k);
}

TEST(MinimizationCache, SummaryJsonIsExact) {
  State st = MakeRandomGas(std::vector<double>(100, kR), 0.3, 5);
  ScaleToPhi(st.packing, 0.68);  // a random glass above jamming
  MinimizerOptions o;
  o.method = MinimizerOptions::Method::kFire;
  o.record_energies = true;
  const MinimizerSummary s = Minimize(o, ContactLaw(), st.packing);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  ASSERT_FALSE(s.energy_history.empty()) << s.BriefReport();
  ASSERT_GT(s.contacts, 0u);
  const std::string text = MinimizerSummaryToJson(s).dump();
  const MinimizerSummary r = MinimizerSummaryFromJson(nlohmann::json::parse(text));
  EXPECT_EQ(MinimizerSummaryToJson(r).dump(), text);
  EXPECT_TRUE(SameBits(r.energy, s.energy));
  EXPECT_TRUE(SameBits(r.residual, s.residual));
  EXPECT_TRUE(SameBits(r.roundoff_floor, s.roundoff_floor));
  EXPECT_TRUE(SameBits(r.stress(0, 1), s.stress(0, 1)));
  EXPECT_EQ(r.energy_history, s.energy_history);
  EXPECT_EQ(r.termination, s.termination);
  EXPECT_EQ(r.method, s.method);
  EXPECT_EQ(r.iterations, s.iterations);
  EXPECT_EQ(r.message, s.message);
  nlohmann::json broken = nlohmann::json::parse(text);
  broken.erase("residual");
  EXPECT_THROW(MinimizerSummaryFromJson(broken), Error);
}

// Every termination survives the checkpoint form (stored as its number: a value added to
// core/termination.h must be added to the cache's table too), and one past the last is refused.
TEST(MinimizationCache, EveryTerminationRoundTrips) {
  MinimizerSummary s;
  int count = 0;
  for (Termination t : {Termination::kConverged, Termination::kEventBudget, Termination::kTimeBudget,
                        Termination::kWallBudget, Termination::kUserStopped, Termination::kFailure,
                        Termination::kIterationBudget, Termination::kMinimizationBudget, Termination::kStepBudget}) {
    s.termination = t;
    const nlohmann::json j = MinimizerSummaryToJson(s);
    EXPECT_EQ(j.at("termination").get<int>(), count++);
    EXPECT_EQ(MinimizerSummaryFromJson(j).termination, t) << TerminationName(t);
  }
  nlohmann::json past = MinimizerSummaryToJson(s);
  past["termination"] = count;
  EXPECT_THROW(MinimizerSummaryFromJson(past), Error);
}

TEST(MinimizationCache, InterruptedBisectionResumesBitForBit) {
  const State start = LsJammed(128, 9);
  JammingPointOptions jo;
  jo.phi_tolerance = 1e-8;  // enough trials that a kill after 5 leaves several to redo
  State ref = start;
  const JammingPointSummary full = LocateJammingPoint(jo, ref);
  ASSERT_EQ(full.termination, Termination::kConverged) << full.message;
  ASSERT_GE(full.minimizations, 8);

  MemoryCache cache;
  cache.kill_after = 5;
  jo.minimizer.cache = &cache;
  State cut = start;
  EXPECT_THROW(LocateJammingPoint(jo, cut), Killed);
  ASSERT_EQ(cache.stores, 5);
  cache.kill_after = 0;
  State resumed = start;
  const JammingPointSummary again = LocateJammingPoint(jo, resumed);
  EXPECT_EQ(cache.hits, 5);
  EXPECT_EQ(cache.stores, 5 + int(full.minimizations) - 5);
  EXPECT_EQ(again.minimizations, full.minimizations);
  EXPECT_EQ(again.iterations, full.iterations);
  EXPECT_TRUE(SameBits(again.phi_c, full.phi_c));
  EXPECT_TRUE(SameBits(again.pressure, full.pressure));
  ASSERT_EQ(resumed.packing.size(), ref.packing.size());
  for (std::size_t i = 0; i < ref.packing.size(); ++i)
    for (int c = 0; c < 3; ++c) ASSERT_TRUE(SameBits(resumed.packing.position[i][c], ref.packing.position[i][c])) << i;
  EXPECT_EQ(resumed.packing.box.h(), ref.packing.box.h());
  ASSERT_EQ(resumed.contacts.size(), ref.contacts.size());
  for (std::size_t c = 0; c < ref.contacts.size(); ++c)
    EXPECT_TRUE(SameBits(resumed.contacts[c].normal_force, ref.contacts[c].normal_force)) << c;
}

}  // namespace
}  // namespace jampack
