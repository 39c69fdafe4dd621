"""jampack: jammed packings of compressible spheres, from Python.

The stages are the command line's (`jampack generate`, `jampack compress`, `jampack moduli`,
`jampack dem`, `jampack analyze`, `jampack sweep`, `jampack report`), run by the same library functions with the same
options: keyword arguments are the command-line flags with '_' for '-', in SI units
(m, Pa, J, N). See docs/python.md.

Stages return ``(State, summary)``; ``summary`` is the dict the command prints with ``--json``
(plus ``stopped`` and ``progress_calls``).

Errors: every failure the library reports (jampack::Error) raises ``jampack.Error``, a subclass
of ``ValueError``, with the library's one-line message (it names the command-line flag, e.g.
"--pressure must be a finite value > 0 [Pa] ..."). Bad keyword values raise before any stage
runs. A stage that does not reach its target raises ``jampack.Error`` with the command's
message ("soft stage did not reach its target ..."). Unknown keywords raise ``TypeError``.

Progress: ``callback(progress)`` with ``progress = {"stage", "fraction" (or None), "line", "milestone"}`` is
called from the library's Reporter while a stage runs (the GIL is released during the stage and
taken for the call). A return value that is not None and false (``False``, ``0``) stops the run:
the stage ends (termination "user-stopped"), no further stage runs, and the call returns the
state as it was then with ``summary["stopped"] = True`` (no exception). An exception raised by
the callback, or Ctrl-C, stops the stage the same way and is then re-raised.
"""

from ._jampack import (  # noqa: F401
    Error,
    State,
    __version__,
    git,
    read,
    set_log,
)
from . import _jampack

import numpy as _np

__all__ = [
    "Error", "State", "read", "generate", "compress", "moduli", "dem", "contact_forces", "analyze", "sweep", "report", "dem_protocol", "read_table",
    "to_ase", "from_ase", "freud_box_points", "set_log", "__version__",
]


def generate(**options):
    """A random packing: `jampack generate` (Lubachevsky-Stillinger hard spheres, then the soft stage).

    Keywords (the flags of `jampack generate`, SI units; defaults as the CLI's):
      n                 number of spheres (required unless from_state or resume)
      seed=1            random seed (sizes, positions, velocities)
      phi=None          target packing fraction
      pressure=None     soft (Hertz) stage to this isotropic pressure [Pa]
      sigma_zz=None     soft stage, uniaxial, to this sigma_zz [Pa]
      jam=False         locate the jamming point phi_c (also the default when no phi/pressure/
                        sigma_zz is given, as in the CLI)
      hard_sphere_only=False, phi_tol=1e-6
      rate=1e-2, size_dist="mono", radius=1e-4 [m], radii_file=None, initial_phi=0.2,
      jam_pressure=0 (automatic: 1e12 with hard_sphere_only, else 1e6), max_events=0,
      max_seconds=0, max_time=0, gap_tol=0 (automatic: 1e-4 at the automatic 1e6, else 1e-9),
      slowdown_pressure=0, slowdown_exponent=0.5, slowdown_floor=0.01, slowdown_end=0
      friction=None     a Coulomb coefficient mu: hard spheres to friction_start_phi (0.55),
                        then the frictional stage to the target; or a list of mu, each from
                        the same hard-sphere packing, written to out=DIR (mu-KK.jpk,
                        friction.csv, friction.json; the State returned is the last mu's and
                        the summary friction.json's)
      friction_start_phi=0.55
      out=None          the CLI's -o: a file (written as the CLI writes it) or, for a friction
                        list, a directory
      soft stage: law="hertz", shear_modulus=29e9 [Pa], poisson=0.2, epsilon=1e-9 [J],
        minimizer="lbfgs", force_tol=1e-12 (frictional: 1e-9), max_step=1e-3,
        max_strain_step=1e-3, pressure_tol=1e-6, relax_cell="none", force_threads=1
      from_state=None   a State to grow from instead of a random gas (CLI --from)
      callback=None     progress callable (see the module docstring)

      checkpoint=None   the CLI's --checkpoint FILE (.jpk): restartable snapshots every
                        checkpoint_every=300 [s] (the soft stage's minimisations in FILE.d);
                        removed when the run completes, kept when it fails or the callback
                        stops it
      resume=None       the CLI's --resume FILE: continue a run stopped by the callback or
                        killed, to the uninterrupted run's state bit for bit; the options come
                        from the checkpoint (only out, checkpoint, checkpoint_every, callback
                        may be given with it)

    Returns (State, summary): apps/generate.cpp RunGenerate, the function behind the command.
    Not available: --json (the summary is returned).
    """
    import os
    for key in ("out", "checkpoint", "resume"):
        if options.get(key) is not None:
            options[key] = os.fspath(options[key])
    return _jampack.generate(**options)


def compress(state, **options):
    """Quasi-static compression of a copy of `state`: `jampack compress` (the input is not changed).

    Exactly one target: phi=, pressure= [Pa], sigma_zz= [Pa] (one value), phi_c=True (locate
    the jamming point, phi_tol=1e-6) or shear="PLANE:GAMMA" (a simple shear of the cell at fixed
    volume, plane yz, xz or xy, in shear_steps=1 equal steps; summary["shear"] has the stress
    tensor after every step). friction=0.0: frictionless (the soft-stage keywords of
    generate); friction=mu > 0: the frictional stage (Hertz + Mindlin, soft/frictional.h) to
    phi, pressure or sigma_zz, continuing a stored tangential history; with friction and
    sigma_zz=[S1, S2, ...] [Pa] and out=DIR, the paper's uniaxial ramp of `compress --friction MU
    --sigma-zz S1,S2,... -o DIR` (DIR/target-KK.jpk, ramp.csv, ramp.json; the summary is ramp.json
    plus tables["ramp"], the state the last target's). out=FILE for one target writes the state
    as `-o FILE` does. callback= as in generate. checkpoint=DIR, checkpoint_every=S [s],
    resume=False: `--checkpoint DIR --checkpoint-every S --resume` (the frictionless stage keeps
    every finished minimisation in DIR; with friction a snapshot of the committed state; a
    sigma_zz ramp keeps its own in out/checkpoint.jpk): a run stopped by the callback or killed
    continues with the same call plus resume=True, to the uninterrupted run's state bit for bit.
    Returns (State, summary): apps/compress.cpp RunCompress, the function behind the command.
    """
    import os
    for key in ("out", "checkpoint"):
        if options.get(key) is not None:
            options[key] = os.fspath(options[key])
    state, summary = _jampack.compress(state, **options)
    if "table" in summary:  # a sigma_zz ramp: its ramp.csv as arrays
        summary["tables"] = {"ramp": read_table(summary["table"])}
    return state, summary


def moduli(state, **options):
    """Elastic moduli of a packing in force balance: `jampack moduli` (stiffness/moduli.h; for a
    frictional state, whose contacts carry tangential forces, or with friction=MU, the 6N
    frictional stiffness matrix of stiffness/frictional_stiffness.h).

    Keywords: law, shear_modulus, poisson, epsilon (each not given comes from the law in the
    state's provenance, else the defaults), friction (Coulomb mu; default the state's when it is
    frictional), max_residual=1e-6, force=False, solver="cholmod" (frictional: also "umfpack"),
    min_contacts (4, or 2 for a frictional state), regularization=1e-10, rigidity_tol=1e-6,
    modes=20 (the lowest eigenvalues of the Hessian, or of the frictional matrix's symmetric
    part, beyond the translations: the certificate; 0 = off), dos=False (moduli --dos: the
    vibrational density of states of a frictionless state, dense, N' <= 2000; dos_bins=100,
    density=2500 [kg/m^3]; result["dos"] = {omega_lo, omega_hi [rad/s], D [s/rad], omega (every
    frequency), omega_star_rad_s, ...}).
    Returns a dict: K, G [Pa] (relaxed), K_affine, G_affine, G_over_K, C / C_affine / C_born
    (6 x 6 Voigt arrays [Pa]), shear_components, pressure, stress (3 x 3), z_nonrattler,
    n_rattlers, rigid, positive_definite (frictional: the symmetric part of K, "stable"),
    frictional, friction, sliding, free_spins, K_emt, G_emt, verdict, law, modes (the dict of
    `moduli --modes --json`: eigenvalues_n_per_m, zero_modes, negative_modes, jammed, ...), dos, ...
    """
    return _jampack.moduli(state, **options)


def dem(state, **options):
    """Discrete-element dynamics of a copy of `state`: `jampack dem STATE` (dem/dem.h), Hertz
    normal + Mindlin tangential forces, rotations, the same contact law as the quasi-static stage.

    Keywords (the flags' names, SI): steps=1000, dt=0 [s] (0: 0.1 Rayleigh time),
    restitution=1.0, damping_model="logarithmic" | "lammps-tsuji", tangential_damping=0,
    global_damping=0 [1/s], spin_damping_ratio=1, strain_rate=None (x, y, z) [1/s],
    servo_pressure=None [Pa], servo_stress=None (sigma_xx, yy, zz) [Pa], servo_rate=0 [1/s],
    servo_gain=0 [1/s], lever="lammps" | "radius", affine_tangential=False, skin=0 [m]
    (0: 0.2 mean radius), friction=0 (Coulomb mu), threads=1 (bit-identical for any count),
    force=False (accept dt above the stability bound), shear_modulus=29e9 [Pa], poisson=0.2,
    density=2500 [kg/m^3], callback=None (progress; False stops the run).
    Returns (State, summary): the summary of `jampack dem --json` (energies, stress, contacts,
    verdict). Not available: --dump, --checkpoint/--resume (--protocol paper: dem_protocol).
    """
    return _jampack.dem(state, **options)


def dem_protocol(out, state=None, **options):
    """The seed paper's DEM protocol: `jampack dem [STATE] --protocol paper -o OUT`
    (apps/dem_protocol.cpp RunPaperProtocol, the same function; dem/protocol.h): isotropic
    compression to jamming, expansion, then uniaxial loading to each target sigma_zz, from a
    generated hard-sphere start (n, seed, radius, size_dist, start_phi=0.55) or `state`.

    out: the output directory (start.jpk, jammed.jpk, unjammed.jpk, target-KK.jpk, dem.csv,
    dem.json; checkpoint.jpk while it runs, dump/ with dump_every). Keywords: the DEM keywords of
    dem (friction, restitution, damping_model, ..., material), stress=[sigma_zz targets] [Pa]
    (increasing), strain_per_step=2e-6, jam_pressure=0 [Pa] (0: a tenth of the first target),
    stress_tol=0.01, max_steps=5e7, chunk=200, load="servo" | "increments",
    checkpoint_every=60 [s], resume=False (continue from out/checkpoint.jpk, bit for bit),
    dump_every=0, callback= (False stops the run: it raises jampack.Error, the checkpoint kept).
    Returns dem.json as a dict, plus "tables": {"dem": {column: array}} (stage names dropped).
    """
    import os

    out = os.fspath(out)
    summary = _jampack.dem_protocol(out, state, **options)
    with open(os.path.join(out, "dem.csv")) as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    names = [c.strip().split(" [")[0] for c in lines[0].rstrip("\n").split(",")]
    rows = [ln.rstrip("\n").split(",") for ln in lines[1:]]
    table = {"stage": [r[0] for r in rows]}
    for k, name in enumerate(names[1:], start=1):
        table[name] = _np.array([float(r[k]) for r in rows])
    summary["tables"] = {"dem": table}
    return summary


def contact_forces(state, **options):
    """The per-contact table of `jampack analyze` (analysis/contact_forces.h StateContactForces).

    Keywords: law, shear_modulus, poisson, epsilon (as moduli). Returns a dict of arrays (copies):
    i, j (int64, i < j), branch (M, 3) = x_j + h shift - x_i [m], shift (M, 3), overlap (M,) [m],
    f_n (M,) [N] (normal force on i is -f_n branch/|branch|), f_t (M, 3) tangential force on i [N]
    (0 frictionless), stiffness (M,) [N/m]; and "law" (which law, from where).
    """
    return _jampack.contact_forces(state, **options)


def read_table(path):
    """A CSV table as jampack writes it (`analyze`, `sweep`, `ramp.csv`, ...): '#' comment lines,
    then a header of "name [unit]" columns, then numbers. Returns a dict name -> float64 array
    (the unit dropped from the key; the units are in the header, SI)."""
    with open(path) as f:
        lines = [ln for ln in f if not ln.startswith("#") and ln.strip()]
    if not lines:
        raise ValueError(f"read_table: {path}: no header line")
    names = [c.strip().split(" [")[0] for c in lines[0].rstrip("\n").split(",")]
    data = _np.loadtxt(lines[1:], delimiter=",", ndmin=2) if len(lines) > 1 else _np.zeros((0, len(names)))
    return {name: data[:, k].copy() for k, name in enumerate(names)}


def _csv_tables(directory):
    """Every *.csv of `directory` (not its subdirectories) by read_table, keyed by file stem."""
    import os

    return {name[:-4]: read_table(os.path.join(directory, name))
            for name in sorted(os.listdir(directory)) if name.endswith(".csv")}


def analyze(state, out=None, **options):
    """The analysis of `jampack analyze STATE -o OUT` (apps/analyze.cpp AnalyzeState, the same
    function): force statistics and the participation number, percolating force chains, g(r),
    S(k), Q4/Q6 and the contact-number distribution.

    Keywords (the flags' names; none of forces/chains/gr/sk/order given: all): forces, chains,
    gr, sk, order (bool); axis="z", layer=1 [mean diameters], bins=25, fmax=5, log_bins=20,
    tail_from=1, gr_bin=0.002 and gr_rmax=3 [mean diameters], sk_grid=128, sk_kmax=10
    [2 pi / L], sk_window="cic", bond_cutoff=1.2; law, shear_modulus, poisson, epsilon (as
    moduli: each not given from the state's provenance, else the defaults).

    out: the directory for the tables and analysis.json (created; the command line's files, byte
    for byte but for the provenance); None: a temporary directory, removed afterwards.
    Returns the dict of analysis.json, plus "tables": {stem: {column: array}} (e.g.
    tables["gr"]["r"], tables["gr"]["g"], tables["contacts"]["f_n"]; read_table for the units).
    """
    import os
    import tempfile

    def run(directory):
        summary = _jampack.analyze(state, directory, **options)
        summary["tables"] = _csv_tables(directory)
        return summary

    if out is not None:
        return run(os.fspath(out))
    with tempfile.TemporaryDirectory(prefix="jampack-analyze-") as tmp:
        return run(os.path.join(tmp, "analysis"))


def sweep(out, state=None, **options):
    """`jampack sweep [STATE] -o OUT` (apps/sweep.cpp RunSweep, the same function): the jamming
    point phi_c by bisection and a compression ladder above it, with the power-law fits of
    p ~ (phi - phi_c)^beta and Z' - Z_iso ~ (phi - phi_c)^theta; for one packing (`state`, or one
    generated seed) or an ensemble of generated seeds; or, with friction=MU, a frictional pressure
    ladder (docs/frictional.md).

    out: the output directory (created), with the command line's files (jammed.jpk, step-KK.jpk,
    sweep.csv, sweep.json, moduli.csv; seed-NNNN/ and ensemble.* for ensembles).
    Keywords (the flags' names, SI): n=1000, seeds=1 (int, "A..B", "A,B" or a list), threads=0
    (packings at once; results do not depend on it), rate=1e-2, size_dist="mono", radius=1e-4 [m],
    initial_phi=0.2; dphi="1e-5:1e-1:20" or (from, to, steps), or pressures= (the same form, [Pa]);
    no_locate, no_fire_retry, phi_tol=1e-6, bootstrap=200, no_states, moduli, resume, overwrite;
    friction=None (mu), friction_start_phi=0.55; the soft-stage keywords of generate (max_step
    defaults to 0.05 here, as in the command); callback= as in generate (False stops the run:
    the stage that was running fails, and the sweep raises jampack.Error).
    Returns the summary the command prints with --json (one packing's sweep.json without rows,
    or ensemble.json) plus "tables": {stem: {column: array}} of the CSV files in `out`.
    """
    import os

    out = os.fspath(out)
    summary = _jampack.sweep(out, state, **options)
    summary["tables"] = _csv_tables(out)
    return summary


def report(sweep_dir, out="report", **options):
    """`jampack report SWEEP_DIR -o OUT` (apps/report.cpp RunReport, the same function): the force
    analysis of every state of a sweep (or `dem --protocol paper`) directory into OUT/data/,
    OUT/data/index.json, then the seed paper's figures and report.md by scripts/report.py.

    Keywords: the analysis keywords of analyze except the selection (forces and chains are
    always on) and the law (each state's own, from its provenance); dos=False (the vibrational
    density of states of every state, N' <= 2000), density=2500 [kg/m^3], python=sys.executable
    (the interpreter with matplotlib that draws the figures), script=None (report.py:
    $JAMPACK_SCRIPTS/report.py, else an installed package's PREFIX/share/jampack/report.py, else
    the source tree's). Returns the dict of index.json.
    """
    import os
    import sys

    options.setdefault("python", sys.executable)
    if options.get("script") is None and "JAMPACK_SCRIPTS" not in os.environ:
        try:  # an installed package (cmake --install): PREFIX/share/jampack/report.py
            from ._install import REPORT_SCRIPT
            if os.path.exists(REPORT_SCRIPT):
                options["script"] = REPORT_SCRIPT
        except ImportError:  # the build tree: the source tree's scripts/report.py
            pass
    return _jampack.report(os.fspath(sweep_dir), os.fspath(out), **options)


def freud_box_points(state):
    """The pair freud takes: (box dict, points) with the box centred at the origin.

    box = {"Lx", "Ly", "Lz", "xy", "xz", "yz"} in freud's convention (tilts dimensionless:
    xy = h[0,1]/Ly, xz = h[0,2]/Lz, yz = h[1,2]/Lz), usable as freud.box.Box(**box);
    points (N, 3) float64: positions wrapped into the cell, shifted by -h (1/2, 1/2, 1/2).
    Upper-triangular cells only (all jampack cells are).
    """
    h = state.box
    if h[1, 0] != 0.0 or h[2, 0] != 0.0 or h[2, 1] != 0.0:
        raise ValueError("freud_box_points: the cell matrix must be upper triangular")
    lx, ly, lz = h[0, 0], h[1, 1], h[2, 2]
    box = {"Lx": lx, "Ly": ly, "Lz": lz, "xy": h[0, 1] / ly, "xz": h[0, 2] / lz, "yz": h[1, 2] / lz}
    s = _np.linalg.solve(h, _np.asarray(state.positions).T).T  # fractional coordinates
    s -= _np.floor(s)
    points = (s - 0.5) @ h.T
    return box, points


def to_ase(state):
    """An ase.Atoms of the packing (needs ase): cell = box columns as rows, pbc, positions [m]
    (ASE's unit is the angstrom: the numbers are metres, unconverted), radii in the array
    "radius", the header in atoms.info["jampack_meta"]. Lossless for from_ase."""
    import ase  # optional dependency

    atoms = ase.Atoms(
        symbols=["X"] * state.n,
        positions=_np.array(state.positions, dtype=float),
        cell=_np.array(state.box).T,
        pbc=True,
    )
    atoms.set_array("radius", _np.array(state.radii, dtype=float))
    if state.velocities is not None:
        atoms.set_array("jampack_velocity", _np.array(state.velocities, dtype=float))
    atoms.info["jampack_meta"] = state.meta
    return atoms


def from_ase(atoms, radii=None):
    """A State from an ase.Atoms: positions as they are, box = cell rows as columns, radii from
    `radii` or the array "radius" (as to_ase writes), the header from info["jampack_meta"]."""
    if radii is None:
        if "radius" not in atoms.arrays:
            raise ValueError("from_ase: give radii= or an Atoms with a 'radius' array")
        radii = atoms.arrays["radius"]
    vel = atoms.arrays.get("jampack_velocity")
    return State(
        _np.array(atoms.get_positions(), dtype=float),
        _np.array(radii, dtype=float),
        _np.array(atoms.cell.array, dtype=float).T,
        velocities=vel,
        meta=atoms.info.get("jampack_meta", {}),
    )
