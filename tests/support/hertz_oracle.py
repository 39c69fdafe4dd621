"""Independent numpy Hertz contact forces of a periodic packing (orthorhombic box), the oracle
the CLI test scripts compare jampack and LAMMPS with:
F = 4/3 E* sqrt(R*) delta^3/2, E* = E / (2 (1 - nu^2)), E = 2 G (1 + nu), R* = R_i R_j / (R_i + R_j)."""
import numpy as np


def hertz_contacts(x, R, L, G=29e9, nu=0.2):
    """x (n, 3) centres [m], R (n,) radii [m], L (3,) box lengths [m] ->
    dict with i, j (pairs i < j in contact), r (their distances), delta (overlaps), f (forces [N]),
    the full minimum-image separation vectors `d` (d[a, b] = x_b - x_a) and distance matrix `dist`."""
    n = len(R)
    d = x[None, :, :] - x[:, None, :]
    d -= L * np.round(d / L)
    dist = np.linalg.norm(d, axis=2)
    i, j = np.triu_indices(n, 1)
    delta = (R[i] + R[j]) - dist[i, j]
    c = delta > 0
    E = 2 * G * (1 + nu)
    Es = E / (2 * (1 - nu * nu))
    ic, jc = i[c], j[c]
    f = 4.0 / 3.0 * Es * np.sqrt(R[ic] * R[jc] / (R[ic] + R[jc])) * delta[c] ** 1.5
    return {"i": ic, "j": jc, "r": dist[ic, jc], "delta": delta[c], "f": f, "d": d, "dist": dist}
