"""Tests of the Python module (run by ctest: tests/CMakeLists.txt sets PYTHONPATH to the built
module and JAMPACK_BINARY to the command line; run by hand with
PYTHONPATH=build/python JAMPACK_BINARY=build/jampack python3 -m pytest tests/python)."""

import json
import math
import os
import subprocess
import threading
import time

import numpy as np
import pytest

import jampack

JAMPACK = os.environ.get("JAMPACK_BINARY", "")


@pytest.fixture(scope="module")
def packed():
    """The packing of issue 16's example, at N = 100: generate(n=100, pressure=1e5, seed=1)."""
    return jampack.generate(n=100, pressure=1e5, seed=1)


def body(path):
    """A .jpk file without its meta line (which holds the command that made it)."""
    lines = open(path).read().splitlines()
    assert lines[0] == "jampack-state 2" and lines[1].startswith("meta ") and lines[2].startswith("law ")
    return lines[2:]


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_generate_equals_cli_bit_for_bit(packed, tmp_path):
    cli = tmp_path / "cli.jpk"
    subprocess.run([JAMPACK, "-q", "generate", "--n", "100", "--seed", "1", "--pressure", "1e5", "-o", str(cli)],
                   check=True)
    ref = jampack.read(str(cli))
    s, _ = packed
    # arrays, bit for bit
    assert np.array_equal(s.positions, ref.positions)
    assert np.array_equal(s.radii, ref.radii)
    assert np.array_equal(s.box, ref.box)
    # and the written file, byte for byte after the meta line (box, particles, contacts)
    py = tmp_path / "py.jpk"
    s.write(str(py))
    assert body(py) == body(cli)
    # the header records the same options and stage summaries, and says where it came from
    m, mr = s.meta, ref.meta
    assert m["options"] == mr["options"]
    assert m["compress"] == mr["compress"]
    assert m["hard_sphere"] == mr["hard_sphere"]
    assert m["provenance"]["command"].startswith("jampack.generate(")


def test_arrays_shapes_dtypes_units(packed):
    s, summary = packed
    assert s.n == 100
    assert s.positions.shape == (100, 3) and s.positions.dtype == np.float64
    assert s.radii.shape == (100,) and s.radii.dtype == np.float64
    assert s.box.shape == (3, 3) and s.box.dtype == np.float64
    assert np.all(s.radii == 1e-4)  # metres: the default radius
    L = s.box[0, 0]
    assert 5e-4 < L < 2e-3  # 100 spheres of radius 0.1 mm at phi ~ 0.64: L = 0.87 mm
    assert np.all(s.box == np.diag(np.diag(s.box)))
    phi = np.sum(4.0 / 3.0 * math.pi * s.radii**3) / np.linalg.det(s.box)
    assert abs(phi - s.phi) <= 1e-14 * phi
    assert abs(summary["phi"] - s.phi) <= 1e-14
    assert abs(summary["pressure"] - 1e5) <= 1e-6 * 1e5 * 1.0001  # --pressure-tol 1e-6
    assert summary["stopped"] is False and summary["failed"] is False and summary["jammed"] is True
    c = s.contacts
    m = len(c["i"])
    assert m == summary["soft"]["contacts"] and m > 0
    assert c["i"].dtype == np.int64 and c["shift"].shape == (m, 3) and c["tangential"].shape == (m, 3)
    assert np.all(c["i"] < c["j"]) and np.all(c["normal_force"] > 0)
    assert s.velocities is None or s.velocities.shape == (100, 3)
    assert isinstance(s.meta, dict)


def test_positions_are_a_view_and_assignment_keeps_it(packed):
    s = packed[0].copy()
    v = s.positions
    v[0, 0] += 1e-6  # writes through
    assert s.positions[0, 0] == v[0, 0]
    new = np.array(s.positions) * 1.0
    new[1] = [0.0, 0.0, 0.0]
    s.positions = new
    assert np.array_equal(v, new)  # the old view sees the new values (same storage)
    with pytest.raises(ValueError, match="N = 100 rows"):
        s.positions = np.zeros((5, 3))
    assert packed[0].positions[0, 0] != s.positions[0, 0]  # copy() is a deep copy


def test_read_write_roundtrip(packed, tmp_path):
    s, _ = packed
    p = tmp_path / "s.jpk"
    s.write(str(p))
    r = jampack.read(str(p))
    assert np.array_equal(r.positions, s.positions) and np.array_equal(r.radii, s.radii)
    assert np.array_equal(r.box, s.box) and r.meta == s.meta and r.law == s.law
    for k in ("i", "j", "shift", "normal_force", "tangential"):
        assert np.array_equal(r.contacts[k], s.contacts[k])


def test_state_constructor():
    L = 1e-3
    s = jampack.State(np.array([[0.0, 0.0, 0.0], [5e-4, 5e-4, 5e-4]]), np.array([1e-4, 1e-4]), [L, L, L],
                      meta={"note": "two spheres"})
    assert s.n == 2 and np.array_equal(s.box, np.diag([L] * 3))
    assert abs(s.phi - 2 * 4 / 3 * math.pi * 1e-12 / L**3) < 1e-15
    assert s.meta == {"note": "two spheres"}
    with pytest.raises(ValueError):
        jampack.State(np.zeros((2, 3)), np.array([1e-4, -1.0]), [L, L, L])


def test_law_is_typed_part_of_the_state(packed, tmp_path):
    """The contact law of a state (the .jpk law line): set by the stage that computed the forces,
    written and read bit for bit, and what moduli and contact_forces use without the provenance."""
    s, _ = packed
    assert s.law == {"kind": "hertz", "shear_modulus_pa": 29e9, "poisson": 0.2, "density_kg_m3": 2500.0,
                     "friction": 0.0, "epsilon_j": 1e-9, "alpha": 2.0}
    # A harmonic packing, its provenance removed: the law line alone gives its forces and moduli,
    # the same numbers as the law given as keywords.
    h, _ = jampack.compress(s, phi=s.phi + 0.01, law="harmonic", epsilon=3e-9)
    assert h.law["kind"] == "harmonic" and h.law["epsilon_j"] == 3e-9
    h.meta = {}
    p = tmp_path / "h.jpk"
    h.write(str(p))
    r = jampack.read(str(p))
    assert r.law == h.law and r.meta == {}
    m, mk = jampack.moduli(r, modes=0), jampack.moduli(r, modes=0, law="harmonic", epsilon=3e-9)
    assert m["law"] == "harmonic (epsilon = 3e-09 J, alpha = 2), from the state's law"
    assert m["K"] == mk["K"] and m["G"] == mk["G"]
    f = jampack.contact_forces(r)
    # harmonic: F_n = (epsilon / sigma) (delta / sigma), sigma = R_i + R_j
    sigma = r.radii[f["i"]] + r.radii[f["j"]]
    assert np.allclose(f["f_n"], 3e-9 / sigma * f["overlap"] / sigma, rtol=1e-12, atol=0)
    # Frictional states record mu; a law set from Python is validated by the library.
    fs, _ = jampack.compress(s, pressure=1.1e5, friction=0.5)
    assert fs.law["friction"] == 0.5 and fs.law["kind"] == "hertz"
    c = s.copy()
    c.law = None
    assert c.law is None
    with pytest.raises(ValueError, match="Poisson ratio must be in"):
        c.law = dict(s.law, poisson=0.7)
    t = jampack.State(s.positions, s.radii, s.box, law=fs.law)
    assert t.law == fs.law


def test_callback_false_stops_the_run():
    calls = []

    def cb(p):
        calls.append(p)
        return False  # stop at the first progress report

    s, summary = jampack.generate(n=200, seed=2, pressure=1e5, callback=cb)
    assert summary["stopped"] is True
    assert summary["termination"] == "user-stopped"
    assert len(calls) == 1 and calls[0]["stage"] == "hard-sphere" and isinstance(calls[0]["line"], str)
    assert "soft" not in summary  # no further stage ran
    assert s.phi < 0.6  # stopped in the hard-sphere stage, well before jamming
    # a callback that returns None (e.g. prints) does not stop
    seen = []
    s2, summary2 = jampack.generate(n=100, pressure=1e5, seed=1, callback=lambda p: seen.append(p["stage"]))
    assert summary2["stopped"] is False and len(seen) > 0 and summary2["progress_calls"] == len(seen)


def test_callback_exception_propagates():
    def cb(p):
        raise KeyError("from the callback")

    with pytest.raises(KeyError, match="from the callback"):
        jampack.generate(n=100, seed=1, pressure=1e5, callback=cb)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(n=100, pressure=-1.0), "--pressure must be a finite value > 0 [Pa] (got -1; leave the option out for none)"),
        (dict(n=100, phi=0.6, pressure=1e5), "give at most one of --phi, --pressure and --sigma-zz"),
        (dict(n=100, rate=1.0), "--rate must be in [0, 0.1] (got 1)"),
        (dict(n=0, pressure=1e5), "--n must be a number of spheres in [1, "),
        (dict(n=100, pressure=1e5, minimizer="newton"), "--minimizer 'newton': use lbfgs, fire or nlopt"),
        (dict(n=100, pressure=1e5, law="hooke"), "--law 'hooke': use hertz or harmonic"),
    ],
)
def test_bad_option_raises_value_error_with_the_library_message(kwargs, message):
    calls = []
    with pytest.raises(ValueError) as e:
        jampack.generate(callback=lambda p: calls.append(p), **kwargs)
    assert str(e.value).startswith(message), str(e.value)
    assert isinstance(e.value, jampack.Error)
    assert calls == []  # raised before any stage ran


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_bad_option_message_is_the_cli_message(tmp_path):
    r = subprocess.run([JAMPACK, "generate", "--n", "100", "--pressure", "-1"], capture_output=True, text=True)
    assert r.returncode != 0
    with pytest.raises(ValueError) as e:
        jampack.generate(n=100, pressure=-1.0)
    assert str(e.value) in r.stderr, (str(e.value), r.stderr)


def test_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError, match="unexpected keyword argument 'presure'"):
        jampack.generate(n=100, presure=1e5)


def test_compress_bad_target(packed):
    with pytest.raises(ValueError, match="give exactly one of --phi, --pressure, --sigma-zz, --phi-c"):
        jampack.compress(packed[0])
    with pytest.raises(ValueError, match="--friction must be a finite Coulomb coefficient"):
        jampack.compress(packed[0], pressure=2e5, friction=-0.5)


def test_gil_released_during_a_stage():
    """A second Python thread runs while the C++ stage runs (no callback: nothing of the stage
    takes the GIL). With the GIL held for the whole call, the thread could only run at the
    call's start and end (the interpreter's switch interval, 5 ms); released, it runs
    throughout: samples in the middle half of the call's duration."""
    stamps = []
    done = threading.Event()

    def spin():
        k = 0
        while not done.is_set():
            k += 1
            if k % 200 == 0:
                stamps.append(time.monotonic())

    t = threading.Thread(target=spin)
    t.start()
    try:
        t0 = time.monotonic()
        jampack.generate(n=150, seed=4, pressure=1e5)
        t1 = time.monotonic()
    finally:
        done.set()
        t.join()
    T = t1 - t0
    assert T > 0.1, T  # long enough for the test to mean something
    middle = [x for x in stamps if t0 + 0.25 * T < x < t1 - 0.25 * T]
    assert len(middle) > 10, (len(middle), len(stamps), T)


def test_compress_and_contact_force_balance(packed):
    s0, _ = packed
    s, summary = jampack.compress(s0, pressure=2e5)
    assert summary["termination"] == "converged" and abs(summary["pressure"] / 2e5 - 1) <= 1.0001e-6
    assert s0.phi < s.phi  # the input is unchanged, the output denser
    assert s.meta["input_meta"]["seed"] == 1 and s.meta["options"]["target_pressure_pa"] == 2e5
    c = jampack.contact_forces(s)
    m = len(c["i"])
    assert m == summary["contacts"]
    assert c["branch"].shape == (m, 3) and c["f_t"].shape == (m, 3) and np.all(c["f_t"] == 0)
    d = np.linalg.norm(c["branch"], axis=1)
    assert np.allclose(c["overlap"], s.radii[c["i"]] + s.radii[c["j"]] - d, rtol=0, atol=1e-15)
    # force balance from the arrays alone: the normal force on i is -f_n n, on j +f_n n
    f = c["f_n"][:, None] * c["branch"] / d[:, None]
    net = np.zeros((s.n, 3))
    np.add.at(net, c["i"], -f)
    np.add.at(net, c["j"], f)
    assert np.max(np.linalg.norm(net, axis=1)) < 1e-9 * np.mean(c["f_n"])
    # pressure from the arrays (virial) = the stage's
    p = np.sum(c["f_n"] * d) / (3 * np.linalg.det(s.box))
    assert abs(p / summary["pressure"] - 1) < 1e-10


def test_moduli(packed):
    s, _ = packed
    m = jampack.moduli(s)
    assert m["C"].shape == (6, 6)
    assert m["K"] > 0 and m["G"] > 0 and m["rigid"] in (True, False)
    assert m["K"] <= m["K_affine"] * (1 + 1e-9) and m["G"] <= m["G_affine"] * (1 + 1e-9)
    C = m["C"]
    K = C[:3, :3].sum() / 9  # stiffness/moduli.h: the isotropic average (C is not exactly symmetric)
    assert abs(K / m["K"] - 1) < 1e-12
    assert m["law"] == "hertz (G = 2.9e+10 Pa, nu = 0.2), from the state's law"
    # the certificate (moduli --modes 20): the Hessian's positive definiteness, eigenvalue by eigenvalue
    md = m["modes"]
    assert md["termination"] == "converged" and len(md["eigenvalues_n_per_m"]) == 20
    assert md["jammed"] == m["positive_definite"] == (md["eigenvalues_n_per_m"][0] > md["zero_threshold_n_per_m"])
    m2 = jampack.moduli(s, poisson=0.3)  # a keyword over the recorded law
    assert m2["law"] == "hertz (G = 2.9e+10 Pa, nu = 0.3), keywords, the rest from the state's law"
    assert m2["K"] != m["K"]
    with pytest.raises(ValueError, match="--solver 'lu': use cholmod, eigen, dense or umfpack"):
        jampack.moduli(s, solver="lu")


def test_frictional_compress(packed):
    s, summary = jampack.compress(packed[0], pressure=1.1e5, friction=0.5)
    assert summary["termination"] == "converged" and summary["friction"] == 0.5
    assert s.rotations is not None and s.rotations.shape == (100, 3)
    c = jampack.contact_forces(s)
    assert np.any(c["f_t"] != 0)  # the Mindlin springs carry load
    # Its moduli from the frictional stiffness matrix: the stage's pressure to 1e-10, the two
    # sparse solvers alike, and the
    # mu = 0 limit of the frictionless input equals its frictionless moduli to 1e-10.
    m = jampack.moduli(s)
    assert m["frictional"] and m["friction"] == 0.5 and m["K"] > 0 and m["G"] > 0
    assert abs(m["pressure"] / summary["pressure"] - 1) < 1e-10
    # The direct sparse LU (UMFPACK) gives the default solver's moduli to 1e-9.
    # The stability spectrum (moduli --modes): its verdict is the moduli's stability test.
    md = m["modes"]
    assert md["termination"] == "converged" and len(md["eigenvalues_n_per_m"]) == 20
    assert md["jammed"] == m["positive_definite"]
    assert (md["negative_modes"] == 0 and md["zero_modes"] == 0) == m["positive_definite"]
    mu = jampack.moduli(s, solver="umfpack", modes=0)
    assert mu["modes"] is None
    assert mu["solver"] == "umfpack LU" and mu["solve_residual"] < 1e-12 and m["solve_residual"] < 1e-12
    assert abs(mu["K"] / m["K"] - 1) < 1e-9 and abs(mu["G"] / m["G"] - 1) < 1e-9
    m0, mf = jampack.moduli(packed[0], friction=0.0), jampack.moduli(packed[0])
    assert m0["frictional"] and not mf["frictional"]
    assert abs(m0["K"] / mf["K"] - 1) < 1e-10 and abs(m0["G"] / mf["G"] - 1) < 1e-10


def test_freud_box_points(packed):
    s, _ = packed
    box, pts = jampack.freud_box_points(s)
    L = np.diag(s.box)
    assert (box["Lx"], box["Ly"], box["Lz"]) == tuple(L) and box["xy"] == box["xz"] == box["yz"] == 0
    assert np.all(pts >= -L / 2 - 1e-18) and np.all(pts < L / 2 + 1e-18)
    # the same points modulo the cell, shifted by half a cell
    d = (pts + L / 2 - s.positions) / L
    assert np.allclose(d - np.round(d), 0, atol=1e-12)
    try:
        import freud  # noqa: F401
    except ImportError:
        return
    fb = freud.box.Box(**box)
    assert np.allclose(fb.wrap(pts), pts)


def test_ase_roundtrip(packed):
    ase = pytest.importorskip("ase")
    s, _ = packed
    a = jampack.to_ase(s)
    assert isinstance(a, ase.Atoms) and len(a) == s.n
    r = jampack.from_ase(a)
    assert np.array_equal(r.positions, s.positions)
    assert np.array_equal(r.radii, s.radii)
    assert np.array_equal(r.box, s.box)
    assert r.meta == s.meta


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_dem_equals_cli_bit_for_bit(packed, tmp_path):
    # jampack.dem and `jampack dem` on the same state and options: the same trajectory (the state
    # bit for bit once written), header, summary and verdict; frictional, so the springs and
    # rotations are in it too.
    src, cli = tmp_path / "in.jpk", tmp_path / "cli.jpk"
    packed[0].write(str(src))
    out = subprocess.run([JAMPACK, "-q", "dem", str(src), "--steps", "300", "--friction", "0.3", "--restitution",
                          "0.7", "--strain-rate", "-100,-100,-100", "-o", str(cli), "--json"],
                         check=True, capture_output=True, text=True)
    ref_summary = json.loads(out.stdout)
    s, summary = jampack.dem(packed[0], steps=300, friction=0.3, restitution=0.7, strain_rate=(-100, -100, -100))
    py = tmp_path / "py.jpk"
    s.write(str(py))
    assert body(py) == body(cli)
    ref = jampack.read(str(cli))
    assert s.meta["options"] == ref.meta["options"] and s.meta["dem"] == ref.meta["dem"]
    for key in ("steps", "pressure", "contacts", "sliding_contacts", "dissipated", "verdict", "jammed"):
        assert summary[key] == ref_summary[key], key
    assert summary["sliding_contacts"] > 0 and np.any(jampack.contact_forces(s)["f_t"] != 0)
    assert packed[0].meta == jampack.read(str(src)).meta  # the input is not changed


def test_dem_bad_option_is_the_cli_message(packed, tmp_path):
    src = tmp_path / "in.jpk"
    packed[0].write(str(src))
    r = subprocess.run([JAMPACK, "dem", str(src), "--restitution", "2", "-o", str(tmp_path / "x.jpk")],
                       capture_output=True, text=True) if os.path.exists(JAMPACK) else None
    with pytest.raises(ValueError) as e:
        jampack.dem(packed[0], restitution=2.0)
    if r is not None:
        assert r.returncode != 0 and str(e.value) in r.stderr
    with pytest.raises(TypeError):
        jampack.dem(packed[0], strain_rate="fast")


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_analyze_equals_cli_and_its_tables_are_the_physics(packed, tmp_path):
    # jampack.analyze(state, out) and `jampack analyze STATE -o DIR` run the same function: the
    # same tables byte for byte (but for the provenance line naming the input), the same summary.
    s, _ = packed
    src = tmp_path / "in.jpk"
    s.write(str(src))
    out = subprocess.run([JAMPACK, "-q", "analyze", str(src), "-o", str(tmp_path / "cli"), "--gr-bin", "0.01",
                          "--json"], check=True, capture_output=True, text=True)
    ref = json.loads(out.stdout)
    r = jampack.analyze(s, out=tmp_path / "py", gr_bin=0.01)
    names = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "py").iterdir()) and "gr.csv" in names
    for name in names:
        if name.endswith(".csv"):
            a = [ln for ln in open(tmp_path / "cli" / name) if not ln.startswith("# input")]
            b = [ln for ln in open(tmp_path / "py" / name) if not ln.startswith("# input")]
            assert a == b, name
    for key in ("n", "contacts", "pressure_pa", "z_mean", "forces", "chains", "gr", "sk", "order"):
        assert r[key] == ref[key], key
    assert r["law"].split(",")[0] == ref["law"].split(",")[0]  # the same law (the text says from where)
    assert r["provenance"]["interface"] == "python" and r["options"]["gr_bin_diameters"] == 0.01
    # the tables as arrays: the pressure from the contact table's virial is the summary's and
    # the compression's; g(r) integrates to the neighbour counts it states
    t = r["tables"]
    c = t["contacts"]
    branch = np.stack([c["branch_x"], c["branch_y"], c["branch_z"]], axis=1)
    p = np.sum(c["f_n"] * np.linalg.norm(branch, axis=1)) / (3 * np.linalg.det(s.box))
    assert abs(p / r["pressure_pa"] - 1) < 1e-12 and abs(p / 1e5 - 1) < 1.0001e-6
    assert len(c["i"]) == r["contacts"] and t["particles"]["radius"].shape == (s.n,)
    g = t["gr"]
    rho = s.n / np.linalg.det(s.box)
    dr = g["r"][1] - g["r"][0]
    shells = 4 * np.pi * g["r"] ** 2 * dr * rho * g["g"]
    assert abs(np.sum(shells) - g["neighbours_within"][-1]) < 0.02 * g["neighbours_within"][-1]
    # without out: a temporary directory, the same numbers
    r2 = jampack.analyze(s, gr=True, gr_bin=0.01)
    assert sorted(r2["tables"]) == ["contacts", "gr", "particles"]
    assert np.array_equal(r2["tables"]["gr"]["g"], g["g"])
    with pytest.raises(ValueError) as e:
        jampack.analyze(s, axis="w")
    assert str(e.value) == "--axis 'w': use x, y or z"
    with pytest.raises(TypeError):
        jampack.analyze(s, gr_bins=0.01)


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_sweep_equals_cli_and_its_table_is_the_physics(tmp_path):
    # jampack.sweep(out, state) and `jampack sweep STATE -o OUT` run the same function: the same
    # states bit for bit, the same table rows and fits.
    s0, _ = jampack.generate(n=100, seed=1, hard_sphere_only=True)
    src = tmp_path / "hs.jpk"
    s0.write(str(src))
    subprocess.run([JAMPACK, "-q", "sweep", str(src), "--dphi", "1e-4:1e-2:4", "--moduli", "-o", str(tmp_path / "cli")],
                   check=True)
    r = jampack.sweep(tmp_path / "py", s0, dphi=(1e-4, 1e-2, 4), moduli=True)
    names = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "py").iterdir()) and "step-03.jpk" in names
    for name in names:
        if name.endswith(".jpk"):
            assert body(tmp_path / "py" / name) == body(tmp_path / "cli" / name), name
        elif name.endswith(".csv"):
            rows = [[ln for ln in open(tmp_path / d / name) if not ln.startswith("#")] for d in ("cli", "py")]
            assert rows[0] == rows[1], name
    ref = json.load(open(tmp_path / "cli" / "sweep.json"))
    for key in ("phi_c", "beta", "theta", "verdict", "ladder"):
        assert r[key] == ref[key], key
    assert r["provenance"]["interface"] == "python" and r["stopped"] is False
    # the table: phi - phi_c on the log ladder, and each row's p the virial of its state
    t = r["tables"]["sweep"]
    assert np.allclose(t["phi"] - r["phi_c"], np.logspace(-4, -2, 4), rtol=1e-9, atol=0)
    for k in range(4):
        s = jampack.read(str(tmp_path / "py" / f"step-{k:02d}.jpk"))
        c = jampack.contact_forces(s)
        p = np.sum(c["f_n"] * np.linalg.norm(c["branch"], axis=1)) / (3 * np.linalg.det(s.box))
        assert abs(p / t["p"][k] - 1) < 1e-10
    assert len(r["tables"]["moduli"]["K"]) == 4 and np.all(r["tables"]["moduli"]["K"] > 0)
    # a callback returning False stops it (the running stage fails: an exception, as the CLI's Ctrl-C)
    with pytest.raises(jampack.Error) as e:
        jampack.sweep(tmp_path / "stopped", s0, dphi=(1e-4, 1e-2, 4), callback=lambda p: False)
    assert "stopped by the reporter" in str(e.value)
    with pytest.raises(ValueError) as e:
        jampack.sweep(tmp_path / "bad", s0, dphi="1e-4:1e-2")
    assert str(e.value).startswith("--dphi '1e-4:1e-2': expected three fields")


def test_sweep_ensemble_statistics(tmp_path):
    # ensemble.json's mean and standard error of beta are those of its per-seed fits
    r = jampack.sweep(tmp_path / "ens", n=100, seeds=[1, 3], dphi=(1e-4, 1e-2, 4), no_states=True)
    beta = np.array([p["beta"] for p in r["per_seed"]])
    assert len(beta) == 2 and r["failed"] == 0
    assert abs(r["beta"]["mean"] - beta.mean()) < 1e-14 and abs(r["beta"]["std_error"] - beta.std(ddof=1) / np.sqrt(2)) < 1e-14
    assert np.array_equal(r["tables"]["ensemble"]["beta"], beta)
    assert sorted(p.name for p in (tmp_path / "ens").iterdir()) == ["ensemble.csv", "ensemble.json", "seed-0001", "seed-0003"]


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_report_equals_cli(tmp_path):
    # jampack.report and `jampack report` run the same function: the same report.md and per-state
    # figures of index.json; each state's participation number is analyze's of that state.
    s0, _ = jampack.generate(n=100, seed=1, hard_sphere_only=True)
    jampack.sweep(tmp_path / "sw", s0, dphi=(1e-4, 1e-2, 3))
    subprocess.run([JAMPACK, "-q", "report", str(tmp_path / "sw"), "-o", str(tmp_path / "cli")], check=True)
    index = jampack.report(tmp_path / "sw", tmp_path / "py")
    assert open(tmp_path / "py" / "report.md").read() == open(tmp_path / "cli" / "report.md").read()
    assert (tmp_path / "py" / "fig1_stress_coordination.png").stat().st_size > 0
    ref = json.load(open(tmp_path / "cli" / "data" / "index.json"))
    states = index["packings"][0]["states"]
    assert len(states) == 4 and index["provenance"]["interface"] == "python"
    for a, b in zip(states, ref["packings"][0]["states"]):
        for key in ("phi", "pressure_pa", "z_mean", "participation", "chains"):
            assert a[key] == b[key], key
    last = jampack.analyze(jampack.read(states[-1]["state"]), forces=True)
    assert states[-1]["participation"] == last["forces"]["normal"]["participation"]
    with pytest.raises(ValueError) as e:
        jampack.report(tmp_path / "nothing", tmp_path / "x")
    assert "not a directory" in str(e.value)


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_dem_protocol_equals_cli(tmp_path):
    # jampack.dem_protocol and `jampack dem --protocol paper` run the same function: every state
    # bit for bit, the same dem.csv, dem.json but for the provenance; the targets are reached.
    args = dict(n=60, seed=2, friction=0.3, restitution=0.7, stress=[1e5])
    subprocess.run([JAMPACK, "-q", "dem", "--protocol", "paper", "--n", "60", "--seed", "2", "--friction", "0.3",
                    "--restitution", "0.7", "--stress", "1e5", "-o", str(tmp_path / "cli")], check=True)
    r = jampack.dem_protocol(tmp_path / "py", **args)
    names = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "py").iterdir()) and "target-00.jpk" in names
    for name in names:
        if name.endswith(".jpk"):
            assert body(tmp_path / "py" / name) == body(tmp_path / "cli" / name), name
    assert open(tmp_path / "py" / "dem.csv").read() == open(tmp_path / "cli" / "dem.csv").read()
    ref = json.load(open(tmp_path / "cli" / "dem.json"))
    assert [k for k in ref if ref[k] != r.get(k)] == ["provenance"]
    t = r["tables"]["dem"]
    assert t["stage"] == ["jammed", "unjammed", "target"]
    assert abs(t["sigma_zz"][-1] / 1e5 - 1) <= 0.01 and t["sigma_zz"][-1] > max(t["sigma_xx"][-1], t["sigma_yy"][-1])
    with pytest.raises(ValueError) as e:
        jampack.dem_protocol(tmp_path / "bad", n=50, stress=[1e6, 1e5])
    assert "must increase" in str(e.value)


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_compress_decompression_equals_cli(packed, tmp_path):
    # compress(phi=below the input) = `compress --phi` below it: the same state bit for bit. Back
    # from phi + 0.01 to phi + 0.005 the packing stays jammed at a lower pressure; far below phi_c
    # every contact opens (p = 0)
    s0, _ = packed
    s1, j1 = jampack.compress(s0, phi=s0.phi + 0.01)
    src, cli = tmp_path / "in.jpk", tmp_path / "cli.jpk"
    s1.write(str(src))
    target = s0.phi + 0.005
    out = subprocess.run([JAMPACK, "-q", "compress", str(src), "--phi", repr(target), "-o", str(cli), "--json"],
                         check=True, capture_output=True, text=True)
    ref = json.loads(out.stdout)
    s, js = jampack.compress(s1, phi=target)
    py = tmp_path / "py.jpk"
    s.write(str(py))
    assert body(py) == body(cli) and js["pressure"] == ref["pressure"] and js["verdict"] == ref["verdict"]
    assert s.phi == pytest.approx(target, rel=1e-14) and 0 < js["pressure"] < j1["pressure"] and js["jammed"]
    g, jg = jampack.compress(s1, phi=0.5)
    assert jg["unjammed"] and jg["pressure"] == 0 and jg["contacts"] == 0 and not jg["jammed"]


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_compress_shear_equals_cli(packed, tmp_path):
    # compress(shear="xz:GAMMA") = `compress --shear xz:GAMMA`: the same state bit for bit; the cell
    # gets the tilt gamma L_z at its volume, and the last step's stress is the virial of the state
    s0, _ = packed
    src, cli = tmp_path / "in.jpk", tmp_path / "cli.jpk"
    s0.write(str(src))
    out = subprocess.run([JAMPACK, "-q", "compress", str(src), "--shear", "xz:1e-3", "--shear-steps", "2", "-o", str(cli),
                          "--json"], check=True, capture_output=True, text=True)
    ref = json.loads(out.stdout)
    s, js = jampack.compress(s0, shear="xz:1e-3", shear_steps=2)
    py = tmp_path / "py.jpk"
    s.write(str(py))
    assert body(py) == body(cli) and js["shear"] == ref["shear"] and js["verdict"] == ref["verdict"]
    L = s0.box[2, 2]
    assert s.box[0, 2] == pytest.approx(1e-3 * L, rel=1e-12) and np.linalg.det(s.box) == pytest.approx(np.linalg.det(s0.box), rel=1e-12)
    c = jampack.contact_forces(s)
    d = np.linalg.norm(c["branch"], axis=1)
    W = np.einsum("m,ma,mb->ab", c["f_n"] / d, c["branch"], c["branch"]) / np.linalg.det(s.box)
    sig = np.array(js["shear"]["steps"][-1]["sigma"])
    assert np.allclose(W, sig, rtol=0, atol=1e-9 * np.trace(sig) / 3)
    with pytest.raises(ValueError) as e:
        jampack.compress(s0, shear="xq:1e-3")
    assert str(e.value) == "--shear: simple shear: plane must be yz, xz or xy (got 'xq')"
    with pytest.raises(ValueError):
        jampack.compress(s0, shear="xz:1e-3", pressure=1e5)


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_moduli_dos_equals_cli(packed, tmp_path):
    # moduli(dos=True) = `moduli --dos FILE`: the same table and figures; 3 N' - 3 modes, D
    # normalised to one, the frequencies' sum rule
    s, _ = packed
    src = tmp_path / "in.jpk"
    s.write(str(src))
    out = subprocess.run([JAMPACK, "-q", "moduli", str(src), "--dos", str(tmp_path / "dos.csv"), "--dos-bins", "40",
                          "--json"], check=True, capture_output=True, text=True)
    ref = json.loads(out.stdout)["dos"]
    m = jampack.moduli(s, dos=True, dos_bins=40)
    v = m["dos"]
    for key in ("modes", "omega_star_rad_s", "omega_max_rad_s", "negative_modes", "sum_rule_error"):
        assert v[key] == ref[key], key
    t = jampack.read_table(str(tmp_path / "dos.csv"))
    assert np.allclose(t["dos_s_per_rad"], v["D"], rtol=1e-8, atol=0) and np.allclose(t["omega_hi_rad_s"], v["omega_hi"], rtol=1e-8)
    assert v["modes"] == len(v["omega"]) == 3 * (m["n"] - m["n_rattlers"]) - 3 and np.all(np.diff(v["omega"]) >= 0)
    assert abs(np.sum(v["D"] * (v["omega_hi"] - v["omega_lo"])) - 1) < 1e-12
    assert jampack.moduli(s)["dos"] is None
    with pytest.raises(ValueError) as e:
        jampack.moduli(s, dos=True, dos_bins=2)
    assert str(e.value).startswith("--dos: ")


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_frictional_sigma_zz_ramp_equals_cli(tmp_path):
    # compress(friction=MU, sigma_zz=[...], out=DIR) = `compress --friction MU --sigma-zz S1,S2 -o DIR`:
    # the target states bit for bit, the table's rows but the timing column; every target's
    # sigma_zz is reached, and is the virial of its state with the tangential forces
    s0, _ = jampack.generate(n=100, pressure=1e4, seed=1)
    src = tmp_path / "in.jpk"
    s0.write(str(src))
    subprocess.run([JAMPACK, "-q", "compress", str(src), "--friction", "0.3", "--sigma-zz", "2e4,5e4", "-o",
                    str(tmp_path / "cli")], check=True)
    s, js = jampack.compress(s0, friction=0.3, sigma_zz=[2e4, 5e4], out=tmp_path / "py")
    for k in range(2):
        assert body(tmp_path / "py" / f"target-{k:02d}.jpk") == body(tmp_path / "cli" / f"target-{k:02d}.jpk")
    a, b = (jampack.read_table(str(tmp_path / d / "ramp.csv")) for d in ("cli", "py"))
    assert sorted(a) == sorted(b) and all(np.array_equal(a[c], b[c]) for c in a if c != "seconds")
    t = js["tables"]["ramp"]
    assert np.all(np.abs(t["sigma_zz"] / np.array([2e4, 5e4]) - 1) < 1e-6) and t["phi"][1] > t["phi"][0]
    assert body(tmp_path / "py" / "target-01.jpk")[:5] and s.meta["compress"]["target"] == 1
    for k in range(2):
        st = jampack.read(str(tmp_path / "py" / f"target-{k:02d}.jpk"))
        c = jampack.contact_forces(st)
        n = c["branch"] / np.linalg.norm(c["branch"], axis=1)[:, None]
        on_j = c["f_n"][:, None] * n - c["f_t"]
        W = np.einsum("ma,mb->ab", on_j, c["branch"]) / np.linalg.det(st.box)
        assert abs(W[2, 2] / t["sigma_zz"][k] - 1) < 1e-9 and np.any(c["f_t"] != 0)
    with pytest.raises(ValueError) as e:
        jampack.compress(s0, sigma_zz=[2e4, 5e4], out=tmp_path / "x")
    assert "needs --friction MU > 0" in str(e.value)
    with pytest.raises(ValueError):
        jampack.compress(s0, friction=0.3, sigma_zz=[2e4, 5e4])


@pytest.mark.skipif(not os.path.exists(JAMPACK), reason="JAMPACK_BINARY (the command line) not given")
def test_generate_frictional_equals_cli(tmp_path):
    # generate(friction=MU, pressure=P) = `generate --friction MU --pressure P`: the same state bit
    # for bit, the same summary but its timings; p with the tangential forces is the target
    cli = tmp_path / "cli.jpk"
    out = subprocess.run([JAMPACK, "-q", "generate", "--n", "100", "--seed", "2", "--friction", "0.3", "--pressure",
                          "1e4", "-o", str(cli), "--json"], check=True, capture_output=True, text=True)
    ref = json.loads(out.stdout)
    s, js = jampack.generate(n=100, seed=2, friction=0.3, pressure=1e4)
    py = tmp_path / "py.jpk"
    s.write(str(py))
    assert body(py) == body(cli)
    for key in ("verdict", "jammed", "phi", "pressure", "friction", "n"):
        assert js[key] == ref[key], key
    for stage, timings in (("frictional", {"seconds"}), ("hard_sphere", {"events_per_second", "wall_seconds"})):
        assert {k: v for k, v in js[stage].items() if k not in timings} == \
               {k: v for k, v in ref[stage].items() if k not in timings}, stage
    c = jampack.contact_forces(s)
    n = c["branch"] / np.linalg.norm(c["branch"], axis=1)[:, None]
    W = np.einsum("ma,mb->ab", c["f_n"][:, None] * n - c["f_t"], c["branch"]) / np.linalg.det(s.box)
    assert abs(np.trace(W) / 3 / 1e4 - 1) < 1.0001e-6 and np.any(c["f_t"] != 0)
    assert s.rotations.shape == (100, 3) and js["jammed"] is True


def test_generate_friction_list_equals_cli(tmp_path):
    # generate(friction=[0, 0.5], pressure=P, out=DIR) = `generate --friction 0,0.5 --pressure P -o DIR`
    # (the same function, apps/generate.cpp RunGenerate): the same per-coefficient states bit for
    # bit and the same friction.csv rows; physics: the frictionless packing is denser, with more
    # contacts, than the frictional one at the same pressure, and mu = 0 stores no spring
    cli, py = tmp_path / "cli", tmp_path / "py"
    subprocess.run([JAMPACK, "-q", "generate", "--n", "64", "--seed", "3", "--friction", "0,0.5", "--pressure", "1e4",
                    "-o", str(cli)], check=True, capture_output=True, text=True)
    s, js = jampack.generate(n=64, seed=3, friction=[0, 0.5], pressure=1e4, out=str(py))
    assert [r["friction"] for r in js["runs"]] == [0.0, 0.5] and js["failed"] is False
    for f in ("mu-00.jpk", "mu-01.jpk"):
        assert body(py / f) == body(cli / f), f
    assert s.law["friction"] == 0.5  # the last coefficient's state
    rows = lambda d: [l for l in open(d / "friction.csv") if not l.startswith("#")]
    strip_time = lambda r: [l.rsplit(",", 1)[0] for l in r]  # the last column is the run time
    assert strip_time(rows(py)) == strip_time(rows(cli))
    t = jampack.read_table(str(py / "friction.csv"))
    assert t["phi"][0] > t["phi"][1] and t["contacts"][0] > t["contacts"][1]
    assert np.all(jampack.read(str(py / "mu-00.jpk")).contacts["tangential"] == 0)
    with pytest.raises(ValueError, match="--friction with several coefficients writes a directory: give -o DIR"):
        jampack.generate(n=64, seed=3, friction=[0, 0.5], pressure=1e4)


def test_generate_checkpoint_resume(tmp_path):
    # generate(checkpoint=FILE): a run stopped by the callback inside the hard-sphere stage keeps
    # the engine's snapshot in FILE; generate(resume=FILE) continues from it (the options from
    # the checkpoint) to the uninterrupted run's state bit for bit, and removes FILE at the end.
    kw = dict(n=500, seed=2, pressure=1e5)
    ref, rs = jampack.generate(**kw)
    ck = tmp_path / "ck.jpk"
    calls = {"n": 0}

    def stop(progress):
        calls["n"] += 1
        return calls["n"] < 40

    part, ps = jampack.generate(checkpoint=ck, checkpoint_every=1e-9, callback=stop, **kw)
    assert ps["stopped"] and ck.exists()
    assert '"stage":"hard-sphere"' in open(ck).read().split("\n")[1]
    with pytest.raises(jampack.Error, match="options come from the checkpoint: n cannot be given"):
        jampack.generate(resume=ck, n=500)
    res, js = jampack.generate(resume=ck)
    assert not ck.exists() and not (tmp_path / "ck.jpk.d").exists()
    a, b = tmp_path / "ref.jpk", tmp_path / "res.jpk"
    ref.write(str(a))
    res.write(str(b))
    assert body(a) == body(b)
    assert js["pressure"] == rs["pressure"] and js["hard_sphere"]["events"] == rs["hard_sphere"]["events"]


def test_compress_friction_checkpoint_resume(tmp_path):
    # compress(friction=..., checkpoint=DIR): a run stopped by the callback leaves the stage's
    # snapshot in DIR; the same call plus resume=True continues from it to the uninterrupted
    # run's state bit for bit (positions, rotations, springs: the file's body) and counts, and
    # DIR is removed at the end. A DIR holding a snapshot without resume is refused.
    s0, _ = jampack.generate(n=300, pressure=1e5, seed=1)
    kw = dict(friction=0.3, pressure=1e7, max_step=2e-4)
    counted = {"ref": 0, "resumed": 0}

    def count(key):
        return lambda progress: counted.__setitem__(key, counted[key] + 1)

    ref, rs = jampack.compress(s0, callback=count("ref"), **kw)
    ck = tmp_path / "ck"
    calls = {"n": 0}

    def stop(progress):
        calls["n"] += 1
        return calls["n"] < 15

    part, ps = jampack.compress(s0, checkpoint=ck, checkpoint_every=1e-9, callback=stop, **kw)
    assert ps["stopped"] and (ck / "frictional.jpk").exists()
    with pytest.raises(jampack.Error, match="add --resume"):
        jampack.compress(s0, checkpoint=ck, checkpoint_every=1e-9, **kw)
    res, js = jampack.compress(s0, checkpoint=ck, checkpoint_every=1e-9, resume=True, callback=count("resumed"),
                               **kw)
    assert not ck.exists()
    assert 0 < counted["resumed"] < counted["ref"] - 10  # it continued: the increments done were not redone
    a, b = tmp_path / "ref.jpk", tmp_path / "res.jpk"
    ref.write(str(a))
    res.write(str(b))
    assert body(a) == body(b)
    assert (js["increments"], js["fire_steps"], js["retries"]) == (rs["increments"], rs["fire_steps"], rs["retries"])
    assert js["increments"] > 20
