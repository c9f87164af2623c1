#!/usr/bin/env bash
# The Python package steps meant to follow `cargo test --workspace --locked` in .ci/run
# (docs/python.md, "Status": not wired in until crates/python has been built once).
set -euo pipefail
cd "$(dirname "$0")/.."
# The Python package (docs/python.md): build the wheel with maturin, install
# it in a fresh virtual environment, run python/tests and execute the notebook.
# PABOC_WHEEL_PROFILE=release builds an optimised wheel (slower to build).
py_start=$(date +%s)
venv="$(mktemp -d)/venv"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet -r python/requirements.txt
rm -rf target/wheels
"$venv/bin/maturin" build --locked --profile "${PABOC_WHEEL_PROFILE:-dev}" \
    --manifest-path crates/python/Cargo.toml --out target/wheels --interpreter "$venv/bin/python"
"$venv/bin/python" -m pip install --quiet target/wheels/paboc-*.whl
PABOC_BIN="$PWD/target/debug/paboc" "$venv/bin/python" -m pytest -q python/tests
MPLBACKEND=Agg "$venv/bin/python" python/run_notebook.py docs/notebooks/paper.ipynb
echo "python package: wheel + pytest + notebook took $(( $(date +%s) - py_start )) s"
