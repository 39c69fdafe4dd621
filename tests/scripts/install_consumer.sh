#!/usr/bin/env bash
# The installable library (issue 16 item 3): `cmake --install` of the build that made the binary
# into a temporary prefix, then
#  - tests/consumer (another CMake project: find_package(jampack CONFIG), target
#    jampack::jampack) configures against the prefix alone, builds and runs: two Hertz spheres
#    give F_n = (4/3) E* sqrt(R*) delta^(3/2) to 1e-14 through the installed library, and the
#    library's AnalyzeState of the pair read back from a state file with its typed law gives the
#    virial pressure F_n d / (3 V) to 1e-14;
#  - the installed binary runs `report` with the installed PREFIX/share/jampack/report.py (not
#    the source tree's), and its figures are written;
#  - the prefix holds the headers, the library, the package files and nothing of the build tree.
# Usage: install_consumer.sh <jampack binary> <scratch dir>
set -uo pipefail
SRC=$(realpath "$(dirname "$0")/../..")
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, finish
BUILD=$(dirname "$JAMPACK")
cmake --install "$BUILD" --prefix "$DIR/prefix" > install.log 2>&1 || { cat install.log >&2; fail "cmake --install exited $?"; }
for f in bin/jampack include/jampack/version.h include/jampack/soft/frictional.h share/jampack/report.py \
         lib/cmake/jampack/jampackConfig.cmake lib/cmake/jampack/jampackTargets.cmake; do
  [ -e "prefix/$f" ] || fail "not installed: $f"
done
ls prefix/lib*/libjampack.a > /dev/null 2>&1 || ls prefix/lib/*/libjampack.a > /dev/null 2>&1 || fail "libjampack.a not installed"
! grep -rq "$BUILD" prefix/lib*/cmake prefix/lib/*/cmake 2> /dev/null || fail "the package files name the build tree"

cmake -S "$SRC/tests/consumer" -B consumer -DCMAKE_PREFIX_PATH="$DIR/prefix" -DCMAKE_BUILD_TYPE=Release > configure.log 2>&1 ||
  { tail -20 configure.log >&2; fail "the consumer does not configure"; }
cmake --build consumer -j1 > build.log 2>&1 || { tail -20 build.log >&2; fail "the consumer does not build"; }
consumer/consumer > consumer.out 2>&1 && grep -qx ok consumer.out && echo "ok   consumer: $(head -1 consumer.out)" ||
  { cat consumer.out >&2; fail "the consumer's Hertz check"; }

# report from the installed binary: it finds PREFIX/share/jampack/report.py
"$JAMPACK" -q sweep --n 100 --seeds 1..1 --dphi 1e-3:1e-2:3 --bootstrap 0 -o sw > /dev/null 2>&1 || fail "sweep exited $?"
env -u JAMPACK_SCRIPTS prefix/bin/jampack report sw -o rep > report.log 2>&1 || { tail -5 report.log >&2; fail "installed report exited $?"; }
grep -q "prefix/share/jampack/report.py" report.log && echo "ok   installed report uses PREFIX/share/jampack/report.py" ||
  fail "installed report did not use the installed script: $(grep 'drawing figures' report.log)"
[ -s rep/report.md ] && ls rep/fig1_stress_coordination.png > /dev/null 2>&1 || fail "installed report wrote no figures"

# the Python package, when the build has it: PREFIX/lib/python3.X/dist-packages/jampack imports
# from there alone, and its report uses the installed report.py, with the figures of the CLI's
PKG=$(find prefix -name "_jampack*.so" -path "*dist-packages/jampack/*" 2> /dev/null | head -1)
if [ -n "$PKG" ]; then
  PYDIR=$(dirname "$(dirname "$PKG")")
  env -u JAMPACK_SCRIPTS PYTHONPATH="$DIR/$PYDIR" /usr/bin/python3 - "$DIR/prefix" > py.log 2>&1 <<'PY' || { cat py.log >&2; fail "the installed Python package"; }
import os, sys
import jampack
prefix = sys.argv[1]
assert os.path.realpath(jampack.__file__).startswith(os.path.realpath(prefix)), jampack.__file__
jampack.set_log(True)
index = jampack.report("sw", "pyrep")
assert len(index["packings"][0]["states"]) == 4, index
assert open("pyrep/report.md").read() == open("rep/report.md").read()
PY
  grep -q "prefix/share/jampack/report.py" py.log && echo "ok   installed Python package: import jampack from PREFIX, report with PREFIX/share/jampack/report.py" ||
    fail "the installed Python package's report did not use the installed script: $(grep 'drawing figures' py.log)"
else
  echo "ok   (no Python package in this build: skipped)"
fi
finish
