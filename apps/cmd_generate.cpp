// jampack generate: the flags (apps/generate.h has the run).
#include "commands.h"
#include "common.h"
#include "generate.h"
#include "jampack/core/error.h"

#include <memory>

namespace jampack::app {

void AddGenerateCommand(CLI::App& app) {
  auto args = std::make_shared<GenerateArgs>();
  CLI::App* c = app.add_subcommand("generate", "Make a packing: a random hard-sphere gas grown (Lubachevsky-Stillinger) to a target phi or, by default (--jam), to a jammed soft packing at its jamming point phi_c; or on to a target --pressure (frictionless or --friction)");
  auto* n_opt = c->add_option("--n", args->n, "Number of spheres");
  auto* phi = c->add_option("--phi", args->phi, "Target packing fraction (hard spheres: < 0.7405 for equal spheres)");
  auto* jam = c->add_flag("--jam", args->jam,
                          "Make a jammed packing (the default): grow hard spheres until jammed (reduced pressure above "
                          "--jam-pressure), then locate the jamming point phi_c of the soft packing by bisection and end "
                          "just above it (isostatic, in force balance)");
  phi->excludes(jam);
  c->add_flag("--hard-sphere-only", args->hard_only,
                                "With --jam: end after the hard-sphere stage (the Lubachevsky-Stillinger packing, "
                                "usually hypostatic at fixed growth rate)");
  c->add_option("--phi-tol", args->phi_tol, "With --jam: bracket width of the jamming point phi_c (default 1e-6)");
  c->add_option("--rate", args->rate, "Growth rate d<d>/dt in units of the thermal speed (dimensionless, default 1e-2; 0 = equilibrium MD)");
  c->add_option("--seed", args->seed, "Random seed (positions, sizes, velocities)");
  c->add_option("--size-dist", args->size_dist, "mono | bi:LARGE_FRACTION:RATIO | uniform:WIDTH | gauss:WIDTH (WIDTH = std/mean of the radius)");
  c->add_option("--radius", args->radius, "Radius [m]: the radius (mono), small radius (bi), mean radius (uniform, gauss); default 1e-4");
  c->add_option("--radii-file", args->radii_file, "Read radii [m] from a file, one a line (cycled to N)");
  c->add_option("--from", args->from, "Continue from an existing state file instead of a random gas");
  c->add_option("--initial-phi", args->initial_phi, "Packing fraction of the initial random gas (default 0.2)");
  c->add_option("--jam-pressure", args->jam_pressure, "Reduced pressure PV/NkT at which the hard spheres count as jammed (default 1e12 with --hard-sphere-only; 1e6 when the soft stage takes the packing further, as it locates its own jamming point)");
  c->add_option("--max-events", args->max_events, "Event budget (0 = unlimited)");
  c->add_option("--max-seconds", args->max_seconds, "Wall-clock budget [s] (0 = unlimited)");
  c->add_option("--max-time", args->max_time, "Reduced simulation-time budget (0 = unlimited)");
  c->add_option("--slowdown-pressure", args->slowdown_pressure, "Reduced pressure above which growth slows (0 = never)");
  c->add_option("--slowdown-exponent", args->slowdown_exponent, "rate * (P_s/Z)^exponent above the slow-down pressure (default 0.5)");
  c->add_option("--slowdown-floor", args->slowdown_floor, "Smallest fraction of the rate the slow-down goes to (default 0.01)");
  c->add_option("--slowdown-end", args->slowdown_end, "Reduced pressure above which the full rate resumes (default 0 = never)");
  c->add_option("--gap-tol", args->gap_tol, "Relative gap below which hard spheres touch, for the contact network (default 1e-9; 1e-4 at the default jamming pressure 1e6 of a soft stage that follows)");
  c->add_option("-o,--output", args->output, "Output file (.jpk native, .xyz, .data LAMMPS)");
  c->add_flag("--json", args->json, "Print a JSON summary on stdout");
  auto* p_opt = c->add_option("--pressure", args->pressure, "After the hard-sphere stage, compress the soft (Hertz) packing to this isotropic pressure [Pa]");
  auto* szz_opt = c->add_option("--sigma-zz", args->sigma_zz, "After the hard-sphere stage, compress the soft packing uniaxially (box height only) to this sigma_zz [Pa]");
  args->soft.AddTo(c);
  auto* fr_opt = c->add_option("--friction", args->friction,
                               "Coulomb friction coefficient mu, or a comma-separated list (default: frictionless). "
                               "Hard spheres grow to --friction-start-phi, then the frictional quasi-static stage (Hertz "
                               "+ Mindlin springs with history, rotations, Coulomb sliding; --force-tol default 1e-9) "
                               "takes the packing to --pressure, --sigma-zz or --phi. A list starts each mu from the "
                               "same hard-sphere packing: -o DIR gets mu-KK.jpk per mu, friction.csv and friction.json "
                               "(phi and Z at the target against mu; a list may include 0)")
                    ->delimiter(',');
  auto* fs_opt = c->add_option("--friction-start-phi", args->friction_start_phi,
                               "With --friction: the packing fraction the hard-sphere stage grows to before the "
                               "frictional stage, below any frictional jamming point (default 0.55)");
  c->add_option("--checkpoint", args->checkpoint, "Write a restartable snapshot (.jpk) to this file during the run (atomic; also when the soft stage starts; the soft stage's finished minimisations go to FILE.d; with --friction, the frictional stage's snapshots between increments, and for a list the shared hard-sphere packing in FILE.hard.jpk; all removed when the run completes; must differ from -o)");
  c->add_option("--checkpoint-every", args->checkpoint_every, "Seconds between checkpoints (default 300)");
  c->add_option("--resume", args->resume, "Continue an interrupted run from its checkpoint file (options are read from it; the output is the uninterrupted run's, bit for bit)");
  c->callback([args, n_opt, phi, p_opt, szz_opt, fr_opt, fs_opt, c] {
    args->force_tol_given = c->get_option("--force-tol")->count() > 0;
    // Zero is not "not given": an explicit --phi 0, --pressure 0 or --sigma-zz 0 is an error.
    RequirePositiveIfGiven(phi, args->phi, "");
    RequirePositiveIfGiven(p_opt, args->pressure, "Pa");
    RequirePositiveIfGiven(szz_opt, args->sigma_zz, "Pa");
    args->n_given = n_opt->count() > 0;
    args->friction_given = fr_opt->count() > 0;
    args->friction_start_phi_given = fs_opt->count() > 0;
    ValidateGenerate(*args);
    RunGenerate(*args);
  });
}

}  // namespace jampack::app
