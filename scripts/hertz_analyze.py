"""Independent Hertz analysis (G = 29 GPa, nu = 0.2) of a LAMMPS data file or a .jpk.

Brute force over all pairs (numpy, minimum image; .jpk cells may be triclinic, images by
rounding fractional coordinates), sharing no code with jampack: energy [J], virial pressure
and stress tensor [Pa, compressive positive], contacts, max |F| [N], <F_n> [N] and the residual max|F|/<F_n>, as JSON on
stdout. Usage: hertz_analyze.py STATE. Used by bench/minimizer_vs_lammps.sh and the validation
scripts to check written states."""
import json, sys
import numpy as np
E = 2 * 29e9 * 1.2
ESTAR = E / (2 * (1 - 0.04))
def hexf(s):
    return float.fromhex(s) if 'x' in s else float(s)
def read(path):
    lines = open(path).read().splitlines()
    if lines[0].startswith('jampack-state'):
        # version 1 has no law line: find the box and particles lines by their keyword
        L = [hexf(v) for v in next(l for l in lines if l.startswith('box ')).split()[1:]]
        k = next(i for i, l in enumerate(lines) if l.startswith('particles '))
        n = int(lines[k].split()[1])
        a = np.array([[hexf(v) for v in l.split()[:4]] for l in lines[k + 1:k + 1 + n]])
        return np.array(L).reshape(3, 3), a[:, 0], a[:, 1:4], 2500.0
    box = np.zeros(3); lo = np.zeros(3); rows = []; sec = None; rho = 2500.0
    for l in lines[1:]:
        s = l.split('#')[0].split()
        if not s:
            continue
        if len(s) == 4 and s[2][1:] == 'lo':
            k = 'xyz'.index(s[2][0]); lo[k] = float(s[0]); box[k] = float(s[1]) - float(s[0])
        elif s[0][0].isalpha():
            sec = s[0]
        elif sec == 'Atoms':
            rows.append((int(s[0]), float(s[2]) / 2, float(s[4]), float(s[5]), float(s[6])))
            rho = float(s[3])
    a = np.array(sorted(rows))
    return np.diag(box), a[:, 1], a[:, 2:5] - lo, rho
def analyze(path):
    h, r, x, rho = read(path)
    box = np.diag(h).copy(); tilted = np.count_nonzero(h - np.diag(box)) > 0; hinv = np.linalg.inv(h)
    n = len(r)
    F = np.zeros((n, 3)); energy = 0.0; W = 0.0; S = np.zeros((3, 3)); fns = []; ks = []
    chunk = max(1, 4_000_000 // n)
    for i0 in range(0, n, chunk):
        i1 = min(n, i0 + chunk)
        d = x[i0:i1, None, :] - x[None, :, :]
        if tilted:
            f = d @ hinv.T
            d = (f - np.round(f)) @ h.T
        else:
            d -= box * np.round(d / box)
        dist = np.sqrt((d * d).sum(-1))
        sig = r[i0:i1, None] + r[None, :]
        ii, jj = np.nonzero((dist < sig) & (np.arange(i0, i1)[:, None] < np.arange(n)[None, :]))
        if len(ii) == 0:
            continue
        dd = dist[ii, jj]; delta = sig[ii, jj] - dd
        rs = r[i0 + ii] * r[jj] / (r[i0 + ii] + r[jj])
        fn = 4.0 / 3.0 * ESTAR * np.sqrt(rs) * delta ** 1.5
        energy += (8.0 / 15.0 * ESTAR * np.sqrt(rs) * delta ** 2.5).sum()
        W += (fn * dd).sum()
        fv = (fn / dd)[:, None] * d[ii, jj]
        S += fv.T @ d[ii, jj]
        np.add.at(F, i0 + ii, fv); np.add.at(F, jj, -fv)
        fns.append(fn); ks.append(2 * ESTAR * np.sqrt(rs * delta))
    fns = np.concatenate(fns); ks = np.concatenate(ks)
    V = abs(np.linalg.det(h)); fmax = np.sqrt((F * F).sum(1)).max()
    m = rho * 4.0 / 3.0 * np.pi * r ** 3
    return dict(n=n, phi=(4.0 / 3.0 * np.pi * r ** 3).sum() / V, contacts=len(fns), energy=energy,
                pressure=W / (3 * V), stress=(S / V).tolist(), max_force=fmax, mean_fn=fns.mean(), residual=fmax / fns.mean(),
                fire_dt_si=0.1 * np.sqrt(m.mean() / ks.mean()))
if __name__ == '__main__':
    print(json.dumps(analyze(sys.argv[1])))
