#!/usr/bin/env bash
# Creates or updates the Python 3.12 virtual environment (the Makefile's install step).
#
#     PYTHON=python3 VENV=.venv bash scripts/install_venv.sh
#
# pybullet has no wheel for Python 3.12, so it compiles from source: against numpy (no build
# isolation), so that getCameraImage returns arrays instead of 200k-element tuples (~10 ms per
# frame saved), and without debug information. Python's own CFLAGS carry `-g`; with `-g0`
# appended the machine code is the same (gcc's -g never changes code generation: the .text
# sections of the two builds compare equal byte for byte), the library is 9 MB instead of
# 108 MB, and the build took 299 s instead of 423 s here (2 cores). The build runs in the
# background while pip installs everything else (about 230 s of downloads and unpacking);
# numpy, setuptools and wheel, which the build uses, are held at their versions meanwhile.
# A second run installs nothing new; pybullet is rebuilt only when the installed one is
# missing or lacks numpy.
set -euo pipefail

PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv}
PY=$VENV/bin/python

"$PYTHON" -c 'import sys; assert sys.version_info[:2] == (3, 12), f"need Python 3.12, got {sys.version.split()[0]} (see .python-version)"'
test -x "$PY" || "$PYTHON" -m venv "$VENV"
# setuptools < 82: what torch and lerobot ask for, so the install below keeps it.
"$PY" -m pip install "setuptools<82" wheel "numpy<2.3"

# The project's requirements (with the dev extra) other than pybullet, and pybullet's own.
reqs=$VENV/requirements-but-pybullet.txt
pybullet_req=$("$PY" scripts/split_requirements.py "$reqs")
held=$VENV/constraints-build.txt
"$PY" -m pip freeze --all | grep -i -E '^(numpy|setuptools|wheel)==' > "$held"

build_pid=
wheels=$VENV/pybullet-wheel
log=$VENV/pybullet-build.log
if ! "$PY" -c 'import sys, pybullet; sys.exit(0 if pybullet.isNumpyEnabled() else 1)' >/dev/null 2>&1; then
    flags="$("$PY" -c 'import sysconfig; print(sysconfig.get_config_var("CFLAGS") or "")') -g0"
    rm -rf "$wheels"
    echo "install_venv: building $pybullet_req in the background (log: $log)"
    CFLAGS=$flags CXXFLAGS=$flags "$PY" -m pip wheel --no-deps --no-build-isolation --no-cache-dir \
        -w "$wheels" "$pybullet_req" >"$log" 2>&1 &
    build_pid=$!
    trap '[ -n "$build_pid" ] && kill "$build_pid" 2>/dev/null || true' EXIT
fi

"$PY" -m pip install -r "$reqs" -c "$held"

if [ -n "$build_pid" ]; then
    if ! wait "$build_pid"; then
        build_pid=
        tail -n 40 "$log" >&2
        echo "install_venv: building $pybullet_req failed (full log: $log)" >&2
        exit 1
    fi
    build_pid=
    "$PY" -m pip install --force-reinstall --no-deps --no-index "$wheels"/pybullet-*.whl
    rm -rf "$wheels"
fi
"$PY" -m pip install -e ".[dev]"
