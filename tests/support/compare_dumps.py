"""Compare two LAMMPS text dumps frame by frame (jampack dem --dump vs lmp on the deck of
jampack convert --to lammps). Columns: id x y z vx vy vz fx fy fz omegax omegay omegaz tqx tqy tqz radius.
Usage: compare_dumps.py OURS LAMMPS [--upto STEP]
Prints one line per quantity group: the largest relative difference over all frames (and the
step where it occurs). Relative differences: positions as |dx| (minimum image) / radius-free
scale = max |displacement from frame 0| over the run (so 1e-8 means 1e-8 of the motion; positions
are taken from the box's lower corner, which a deforming LAMMPS box moves), other
columns as |a - b| / max |b| over that frame and column group. Prints JSON on the last line."""
import json, sys
import numpy as np

def read(path):
    frames = {}
    lines = open(path).read().split('\n')
    k = 0
    while k < len(lines):
        if lines[k].startswith('ITEM: TIMESTEP'):
            step = int(lines[k + 1]); n = int(lines[k + 3])
            lo = np.array([float(lines[k + 5 + d].split()[0]) for d in range(3)])
            L = np.array([float(lines[k + 5 + d].split()[1]) for d in range(3)]) - lo
            rows = np.array([[float(v) for v in lines[k + 9 + i].split()] for i in range(n)])
            rows = rows[np.argsort(rows[:, 0])]
            # positions from the box's lower corner: LAMMPS's fix deform keeps the centre
            # fixed, jampack the origin (the same packing, shifted)
            rows[:, 1:4] -= lo
            frames[step] = (L, rows)
            k += 9 + n
        else:
            k += 1
    return frames

a = read(sys.argv[1]); b = read(sys.argv[2])
upto = None
if '--upto' in sys.argv:
    upto = int(sys.argv[sys.argv.index('--upto') + 1])
steps = sorted(set(a) & set(b))
if upto is not None:
    steps = [s for s in steps if s <= upto]
if not steps:
    print("no common frames"); sys.exit(2)
x0 = b[steps[0]][1][:, 1:4]
L = b[steps[0]][0]
disp = 0.0
for s in steps:
    d = b[s][1][:, 1:4] - x0; d -= L * np.round(d / L); disp = max(disp, np.abs(d).max())
groups = {'x': (1, 4), 'v': (4, 7), 'f': (7, 10), 'omega': (10, 13), 'torque': (13, 16)}
worst = {g: (0.0, None) for g in groups}
for s in steps:
    ra, rb = a[s][1], b[s][1]
    for g, (c0, c1) in groups.items():
        da = ra[:, c0:c1] - rb[:, c0:c1]
        if g == 'x':
            da -= b[s][0] * np.round(da / b[s][0])
            scale = disp
        else:
            scale = np.abs(rb[:, c0:c1]).max()
        if scale == 0:
            continue
        rel = np.abs(da).max() / scale
        if rel > worst[g][0]:
            worst[g] = (rel, s)
box = max(float(np.abs(a[s][0] / b[s][0] - 1).max()) for s in steps)  # box lengths (a deforming box)
for g, (r, s) in worst.items():
    print(f"{g:7s} max relative difference {r:.3e} (step {s})")
print(f"box     max relative difference {box:.3e}")
print(json.dumps({g: r for g, (r, s) in worst.items()} | {"box": box, "frames": len(steps), "displacement": disp}))
