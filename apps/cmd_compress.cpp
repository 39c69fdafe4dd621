// jampack compress: the flags (apps/compress.h has the run).
#include "commands.h"
#include "common.h"
#include "compress.h"
#include "jampack/core/error.h"

#include <memory>

namespace jampack::app {

void AddCompressCommand(CLI::App& app) {
  auto args = std::make_shared<CompressArgs>();
  CLI::App* c = app.add_subcommand("compress", "Quasi-static compression or decompression of a packing (Hertz or harmonic spheres; Hertz-Mindlin with --friction): affine steps + energy minimisation to a target phi or pressure (isotropic) or sigma_zz (uniaxial, z only), to the jamming point (--phi-c), or a simple shear");
  c->add_option("input", args->input, "Input state (.jpk, .xyz, .data, x y z r table)")->required();
  auto* phi = c->add_option("--phi", args->phi, "Target packing fraction, at most 0.9: above the input's (compression) or below it (decompression, in the same affine steps of at most --max-step)");
  auto* p = c->add_option("--pressure", args->pressure, "Target isotropic pressure [Pa]");
  auto* szz = c->add_option("--sigma-zz", args->sigma_zz_list,
                            "Target sigma_zz [Pa]: uniaxial compression, only the box height Lz and z coordinates are "
                            "strained. With --friction, a comma-separated list is the paper's ramp: -o DIR gets "
                            "target-KK.jpk per target, ramp.csv and ramp.json")
                  ->delimiter(',');
  phi->excludes(p);
  szz->excludes(phi);
  szz->excludes(p);
  auto* pc = c->add_flag("--phi-c", args->locate, "Locate the jamming point phi_c by bisection (O'Hern et al. 2003) and write the packing just above it");
  pc->excludes(phi);
  pc->excludes(p);
  pc->excludes(szz);
  c->add_option("--phi-tol", args->phi_tol, "Bisection bracket width on phi_c (default 1e-6)");
  auto* sh = c->add_option("--shear", args->shear,
                           "Simple shear at fixed volume, PLANE:GAMMA (plane yz: y += gamma z, xz: x += gamma z, xy: x += "
                           "gamma y; |gamma| <= 1): the cell tilts (triclinic), the grains follow affinely and relax; the "
                           "stress tensor after each step is in --json under shear.steps");
  c->add_option("--shear-steps", args->shear_steps, "Equal increments of --shear, each minimised (default 1)");
  sh->excludes(phi);
  sh->excludes(p);
  sh->excludes(szz);
  sh->excludes(pc);
  args->soft.AddTo(c);
  c->add_option("--friction", args->friction,
                "Coulomb friction coefficient mu (default 0: frictionless). mu > 0: the frictional stage (Hertz + "
                "Mindlin springs with history, rotations, Coulomb sliding; FIRE on forces and torques, --force-tol "
                "default 1e-9) to --phi, --pressure or --sigma-zz; an input's tangential history is continued");
  c->add_option("-o,--output", args->output,
                "Output state (written atomically); contacts carry normal forces (and, with --friction, the "
                "tangential springs)");
  c->add_flag("--json", args->json, "Print a JSON summary on stdout");
  c->add_option("--checkpoint", args->checkpoint,
                "Keep every finished minimisation in this directory (one .jpk each, atomic); with --friction a "
                "snapshot of the committed state (DIR/frictional.jpk, atomic) every --checkpoint-every seconds; "
                "removed when the run completes");
  c->add_option("--checkpoint-every", args->checkpoint_every,
                "With --friction and --checkpoint, or a --friction --sigma-zz ramp (-o DIR/checkpoint.jpk): seconds "
                "between snapshots, taken between increments (default 60)");
  c->add_flag("--resume", args->resume,
              "Continue an interrupted run (same command line plus --resume): the minimisations in --checkpoint DIR "
              "whose input and options match bit for bit are reused, or with --friction the run continues from "
              "the snapshot (a --sigma-zz ramp: from -o DIR/checkpoint.jpk), so the output is the uninterrupted "
              "run's");
  c->callback([args, phi, p, szz, c] {
    args->force_tol_given = c->get_option("--force-tol")->count() > 0;
    args->checkpoint_every_given = c->get_option("--checkpoint-every")->count() > 0;
    // Zero is not "not given": an explicit --phi 0, --pressure 0 or --sigma-zz 0 is an error.
    RequirePositiveIfGiven(phi, args->phi, "");
    RequirePositiveIfGiven(p, args->pressure, "Pa");
    for (double s : args->sigma_zz_list) RequirePositiveIfGiven(szz, s, "Pa");
    args->sigma_zz = args->sigma_zz_list.empty() ? 0.0 : args->sigma_zz_list.front();
    RunCompress(*args);
  });
}

}  // namespace jampack::app
