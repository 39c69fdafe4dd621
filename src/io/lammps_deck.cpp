// LAMMPS input deck for the DEM engine's model (see include/jampack/io/lammps_deck.h).
#include "jampack/io/lammps_deck.h"

#include "jampack/core/error.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

namespace jampack {

namespace {
std::string G17(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}
}  // namespace

double TsujiEquivalentRestitution(double e) {
  if (!(e > 0.0 && e < 1.0)) throw Error("lammps deck: restitution must be in (0, 1) for the tsuji conversion");
  const double le = std::log(e);
  const double beta = -2.0 * std::sqrt(5.0 / 6.0) * le / std::sqrt(le * le + M_PI * M_PI);
  const double target = beta * std::sqrt(1.5);  // alpha sqrt(4/3) = beta sqrt(2)
  // alpha decreases monotonically on [0, 1] (alpha(0) = 1.2728, alpha(1) = 3e-4).
  double lo = 0.0, hi = 1.0;
  if (!(target <= TsujiAlpha(lo) && target >= TsujiAlpha(hi))) {
    std::ostringstream s;
    s << "lammps deck: restitution " << e << " has no equivalent in LAMMPS's tsuji damping (alpha " << target
      << " outside [" << TsujiAlpha(hi) << ", " << TsujiAlpha(lo) << "])";
    throw Error(s.str());
  }
  for (int it = 0; it < 200 && hi - lo > 0.0; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    (TsujiAlpha(mid) > target ? lo : hi) = mid;
  }
  return std::fabs(TsujiAlpha(lo) - target) <= std::fabs(TsujiAlpha(hi) - target) ? lo : hi;
}

std::string LammpsPairCoeff(const DemOptions& o, const Material& m) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("lammps deck: " + why);
  if (!m.IsValid(&why)) throw Error("lammps deck: " + why);
  if (o.global_damping != 0.0 && std::fabs(o.spin_damping_ratio - kLammpsSpinDampingRatio) > 1e-9 * kLammpsSpinDampingRatio)
    throw Error("lammps deck: global damping is written as fix langevin ... omega yes, which damps the spin with (10/3) I / "
                "damp: it needs spin damping ratio 10/3 (--spin-damping-ratio 3.3333333333333335; got " +
                G17(o.spin_damping_ratio) + ")");
  if (o.servo.Active())
    throw Error("lammps deck: the stress servo has no equivalent in the deck (LAMMPS's barostats are not this servo)");
  if (o.lever_arm != DemOptions::LeverArm::kLammps)
    throw Error("lammps deck: LAMMPS's torque lever is R - delta/2 (lever_arm kLammps, CLI --lever lammps)");
  std::string damp_coeff, damping;
  if (o.restitution == 1.0) {
    damp_coeff = "0";
    damping = "velocity";
  } else if (o.damping == DemOptions::Damping::kTsujiLammps) {
    damp_coeff = G17(o.restitution);
    damping = "tsuji";
  } else {
    damp_coeff = G17(TsujiEquivalentRestitution(o.restitution));
    damping = "tsuji";
  }
  return "pair_coeff * * hertz/material " + G17(m.YoungModulus()) + " " + damp_coeff + " " + G17(m.poisson) +
         " tangential mindlin/force NULL " + G17(o.tangential_damping) + " " + G17(m.friction) + " damping " + damping;
}

LammpsDeckFiles WriteLammpsDeck(const State& state, const DemOptions& o, const Material& m, const std::string& dir,
                                std::int64_t dump_every, const std::vector<DemScheduleSegment>& segments) {
  const std::string pair = LammpsPairCoeff(o, m);
  std::string why;
  if (!state.IsValid(&why)) throw Error("lammps deck: invalid state: " + why);
  if (!state.packing.box.IsOrthorhombic()) throw Error("lammps deck: only orthorhombic boxes are supported");
  if (dump_every < 0) throw Error("lammps deck: dump interval must be >= 0");
  if (!segments.empty() && !o.strain_rate.isZero(0.0))
    throw Error("lammps deck: a replayed schedule sets the strain rate itself (give none)");
  for (std::size_t k = 0; k < segments.size(); ++k)
    if (segments[k].steps < 1 || !segments[k].rate.allFinite())
      throw Error("lammps deck: schedule segment " + std::to_string(k + 1) + " has " + std::to_string(segments[k].steps) +
                  " steps or a non-finite rate");
  const double dt = DemTimeStep(o, m, state);
  const double skin = o.skin > 0.0 ? o.skin : 0.2 * state.packing.MeanRadius();
  namespace fs = std::filesystem;
  if (fs::exists(dir) && !fs::is_directory(dir)) throw Error(dir + ": exists and is not a directory");
  fs::create_directories(dir);
  LammpsDeckFiles files;
  files.data = (fs::path(dir) / "data.jampack").string();
  files.input = (fs::path(dir) / "in.jampack").string();
  files.dump = "dump.lammps";
  State st = state;
  if (st.velocity.empty()) st.velocity.assign(st.packing.size(), Vec3::Zero());
  if (st.angular_velocity.empty()) st.angular_velocity.assign(st.packing.size(), Vec3::Zero());
  WriteLammpsData(st, files.data, m.density);
  const std::int64_t every = dump_every > 0 ? dump_every : std::max<std::int64_t>(1, o.steps);
  WriteFileAtomic(files.input, [&](std::ostream& out) {
    auto deform = [&](const Vec3& rate) {  // fix deform at a true strain rate, positions remapped
      out << "fix 3 all deform 1";
      for (int k = 0; k < 3; ++k)
        if (rate[k] != 0.0) out << " " << "xyz"[k] << " trate " << G17(rate[k]);
      out << " remap x\n";
    };
    out << "# LAMMPS (29 Sep 2021, GRANULAR) deck written by jampack: the model of jampack dem\n"
        << "# (include/jampack/io/lammps_deck.h). Run in this directory: lmp -in in.jampack\n"
        << "# Contact history of the input state (State::contacts) is NOT transferred: LAMMPS starts\n"
        << "# every contact with a zero tangential spring.\n"
        << "units si\n"
        << "atom_style sphere\n"
        << "atom_modify map array\n"
        << "boundary p p p\n"
        << "newton off\n"
        << "comm_modify vel yes\n"
        << "read_data data.jampack\n"
        << "neighbor " << G17(skin) << " bin\n"
        << "neigh_modify delay 0 every 1 check yes\n"
        << "pair_style granular\n"
        << pair << "\n"
        << "fix 1 all nve/sphere\n";
    if (o.global_damping > 0.0)  // -m v / damp, -(10/3) I w / damp; at T = 0 the random force is zero
      out << "fix 2 all langevin 0.0 0.0 " << G17(1.0 / o.global_damping) << " 1 omega yes\n";
    if (!o.strain_rate.isZero(0.0)) deform(o.strain_rate);
    out << "timestep " << G17(dt) << "\n";
    const char* columns = " id x y z vx vy vz fx fy fz omegax omegay omegaz tqx tqy tqz radius";
    if (segments.empty()) {
      out << "thermo " << every << "\n"
          << "dump 1 all custom " << every << " " << files.dump << columns << "\n"
          << "dump_modify 1 format float %.17g sort id\n"
          << "run " << o.steps << "\n";
      return;
    }
    std::int64_t total = 0;
    for (const DemScheduleSegment& g : segments) total += g.steps;
    out << "# replay of a jampack dem --protocol run: " << segments.size() << " segments, " << total << " steps\n"
        << "thermo_style custom step atoms ke press pxx pyy pzz vol\n"
        << "thermo_modify format float %.17g\n"
        << "thermo " << total << "\n";
    for (const DemScheduleSegment& g : segments) {
      const bool moving = !g.rate.isZero(0.0);
      if (moving) deform(g.rate);
      out << "run " << g.steps << " post no\n";
      if (moving) out << "unfix 3\n";
    }
    out << "write_dump all custom " << files.dump << columns << " modify format float %.17g sort id\n";
  });
  return files;
}

}  // namespace jampack
