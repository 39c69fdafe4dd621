# Helpers shared by the benchmark scripts (sourced; expects PY = a python3 with numpy).

# replicate IN.xyz OUT.xyz: the 2x2x2 periodic replica of an extended-XYZ packing (force balance
# is kept exactly, so a jammed replica is jammed).
replicate() {  # in.xyz out.xyz: 2x2x2 periodic replica (force balance is kept exactly)
  $PY - "$1" "$2" <<'PY'
import sys, re
lines = open(sys.argv[1]).read().splitlines()
n = int(lines[0]); head = lines[1]
lat = [float(v) for v in re.search(r'Lattice="([^"]*)"', head).group(1).split()]
L = (lat[0], lat[4], lat[8])
out = []
for ix in range(2):
    for iy in range(2):
        for iz in range(2):
            for l in lines[2:2 + n]:
                f = l.split()
                x, y, z = float(f[1]) + ix * L[0], float(f[2]) + iy * L[1], float(f[3]) + iz * L[2]
                out.append("%s %r %r %r %s" % (f[0], x, y, z, " ".join(f[4:])))
head = re.sub(r'Lattice="[^"]*"', 'Lattice="%r 0 0 0 %r 0 0 0 %r"' % (2 * L[0], 2 * L[1], 2 * L[2]), head)
open(sys.argv[2], "w").write("%d\n%s\n%s\n" % (8 * n, head, "\n".join(out)))
PY
}

