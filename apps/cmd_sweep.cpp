// jampack sweep: the command line of apps/sweep.h (the options as flags, --json on stdout).
#include "commands.h"
#include "sweep.h"

#include <iostream>
#include <memory>

namespace jampack::app {

void AddSweepCommand(CLI::App& app) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* c = app.add_subcommand("sweep", "Locate the jamming point phi_c and compress through a ladder above it (one packing or an ensemble of seeds); fits p ~ (phi - phi_c)^beta and Z' - Z_iso ~ (phi - phi_c)^theta");
  c->add_option("input", args->input, "Input state (.jpk, .xyz, .data); without it, packings are generated (hard-sphere jamming) per seed");
  c->add_option("--n", args->n, "Spheres per generated packing (default 1000)");
  c->add_option("--seeds", args->seeds, "Seeds of the generated packings: A..B, A,B,C or A (default 1)");
  c->add_option("--threads", args->threads, "Packings run at once (default 0 = one per core); results do not depend on it");
  c->add_option("--rate", args->rate, "Hard-sphere growth rate (default 1e-2)");
  c->add_option("--size-dist", args->size_dist, "mono | bi:LARGE_FRACTION:RATIO | uniform:WIDTH | gauss:WIDTH (default mono)");
  c->add_option("--radius", args->radius, "Radius [m] (default 1e-4)");
  c->add_option("--initial-phi", args->initial_phi, "Packing fraction of the initial random gas (default 0.2)");
  // A log-spaced ladder is quasi-static in log(phi - phi_c): each rung is one affine step of
  // at most 0.62 (phi - phi_c) (20 rungs per 4 decades). Substeps of 1e-3 change no fitted
  // exponent (measured: beta 1.5371 vs 1.5377, theta 0.543 vs 0.542, N = 500) at 1.6x the cost.
  args->soft.max_step = 0.05;
  args->soft.AddTo(c);
  auto* d = c->add_option("--dphi", args->dphi, "Ladder phi - phi_c, log-spaced FROM:TO:STEPS (default 1e-5:1e-1:20)");
  auto* p = c->add_option("--pressures", args->pressures, "Instead: a pressure ladder [Pa], log-spaced FROM:TO:STEPS");
  d->excludes(p);
  c->add_flag("--no-locate", args->no_locate, "Do not locate phi_c by bisection: the delta-phi ladder is then above the input phi and the fits use a free phi_c");
  c->add_flag("--no-fire-retry", args->no_fire_retry, "Keep a step whose p or phi dropped (default: redo it from the previous step with FIRE and keep FIRE's state if it stays on the branch)");
  c->add_option("--phi-tol", args->phi_tol, "Bisection bracket width on phi_c (default 1e-6)");
  c->add_option("--bootstrap", args->bootstrap, "Bootstrap resamples of the fits (default 200)");
  c->add_option("-o,--output", args->output, "Output directory (created)")->required();
  c->add_flag("--no-states", args->no_states, "Do not write the state of every step");
  c->add_flag("--moduli", args->moduli, "Elastic moduli (stiffness matrix, CHOLMOD) at every step: moduli.csv, and the rigidity onset in sweep.json");
  c->add_flag("--resume", args->resume, "Reuse the finished packings already in the output directory (same options; every file is checked, and a missing or broken one makes its packing run again); with --friction, keep the finished rungs and continue from the last step state");
  c->add_flag("--overwrite", args->overwrite, "With --resume: recompute packings that were run with other options (otherwise refused)");
  c->add_flag("--json", args->json, "Print the JSON summary (one packing's sweep.json without rows, or ensemble.json) on stdout");
  c->add_option("--friction", args->friction,
                "Frictional ladder (Coulomb mu >= 0): the frictional quasi-static stage up --pressures from the input "
                "state, with --moduli the frictional stiffness matrix per rung (docs/frictional.md)");
  c->add_option("--friction-start-phi", args->friction_start_phi,
                "With --friction and no input: hard spheres grow to this phi, then the frictional stage takes them "
                "through jamming on the first rung (default 0.55)");
  c->add_option("--checkpoint-every", args->checkpoint_every,
                "With --friction: seconds between snapshots of the rung in progress (DIR/rung-checkpoint.jpk, atomic; "
                "--resume continues inside that rung); default 60");
  c->callback([args, c] {
    args->friction_given = c->get_option("--friction")->count() > 0;
    args->force_tol_given = c->get_option("--force-tol")->count() > 0;
    const nlohmann::json summary = RunSweep(*args);
    if (args->json) std::cout << summary.dump(2) << std::endl;
  });
}

}  // namespace jampack::app
