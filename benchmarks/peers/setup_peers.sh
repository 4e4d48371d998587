#!/usr/bin/env bash
# Create the two peer-code virtual environments for benchmarks/peers (idempotent).
#
#   /work/peers/venv-jaxsph : jax-sph 0.1.0 (PyPI) with jax/jaxlib 0.4.29 and numpy 1.26
#   /work/peers/venv-pysph  : PySPH 1.0b2 (PyPI sdist, compiled with Cython; about 5-10 min)
#
# Usage: bash benchmarks/peers/setup_peers.sh [PEERS_DIR]     (default /work/peers)
#        PYTHON=python3.11 bash benchmarks/peers/setup_peers.sh
# Everything runs under `nice -n 15` (the benchmark machine is shared). Only PyPI is used.
#
# Notes (what was needed to make it work, 2-core Debian 12, CPython 3.11.7):
# * jax-sph 0.1.0 declares Requires-Python ">=3.9,<=3.11", which pip reads as excluding 3.11.x
#   patch releases, so pip refuses it on 3.11.7. Installing it with --ignore-requires-python
#   *together with* its dependencies makes pip pick dependency releases that do not support
#   3.11 (e.g. a scipy sdist that needs 3.12). So the dependencies are installed first with the
#   normal resolver, pinned (requirements-jaxsph.txt, the freeze used for the measured table),
#   then jax-sph itself with --no-deps --ignore-requires-python.
# * PySPH 1.0b2's build backend needs numpy>=2 and cyarray (pulled in automatically with pip's
#   build isolation); `--no-build-isolation` with numpy<2 / cython<3 fails. Plain
#   `pip install pysph==1.0b2` works. Runtime versions are pinned in requirements-pysph.txt.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PEERS="${1:-${PEERS_DIR:-/work/peers}}"
PYTHON="${PYTHON:-python3.11}"
NICE="nice -n 15"
mkdir -p "$PEERS"

# ---- jax-sph -----------------------------------------------------------------------------------
J="$PEERS/venv-jaxsph"
if [ -x "$J/bin/python" ] && "$J/bin/python" -c "
import importlib.metadata as m, sys
ok = m.version('jax-sph') == '0.1.0' and m.version('jax') == '0.4.29' and m.version('numpy') < '2'
sys.exit(0 if ok else 1)" 2>/dev/null; then
  echo "jax-sph venv ok: $J"
else
  echo "creating $J"
  rm -rf "$J"
  $NICE "$PYTHON" -m venv "$J"
  $NICE "$J/bin/pip" install -q -r "$HERE/requirements-jaxsph.txt"
  $NICE "$J/bin/pip" install -q --no-deps --ignore-requires-python "jax-sph==0.1.0"
  "$J/bin/python" -c "import jax_sph.solver, jax, numpy; print('jax-sph ok, jax', jax.__version__, 'numpy', numpy.__version__)"
fi

# ---- PySPH -------------------------------------------------------------------------------------
P="$PEERS/venv-pysph"
if [ -x "$P/bin/python" ] && "$P/bin/python" -c "
import importlib.metadata as m, sys
sys.exit(0 if m.version('pysph') == '1.0b2' else 1)" 2>/dev/null; then
  echo "pysph venv ok: $P"
else
  echo "creating $P (compiles PySPH's Cython extensions; several minutes)"
  rm -rf "$P"
  $NICE "$PYTHON" -m venv "$P"
  if [ -f "$HERE/requirements-pysph.txt" ]; then
    # runtime dependencies at the measured versions first, then PySPH (build isolated)
    grep -iv '^pysph==' "$HERE/requirements-pysph.txt" | $NICE "$P/bin/pip" install -q -r /dev/stdin
  fi
  $NICE "$P/bin/pip" install -q "pysph==1.0b2"
  "$P/bin/python" -c "import pysph, pysph.base.nnps; print('pysph ok', pysph.__version__)"
fi
