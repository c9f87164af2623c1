#!/usr/bin/env bash
# The Python package's CI steps (docs/python.md), run by .ci/run after
# `cargo test --workspace --locked`: build the wheel with maturin, install it
# in a fresh virtual environment, run python/tests (pytest) and execute the
# notebook docs/notebooks/paper.ipynb (nbclient).
#
# Honours CARGO_TARGET_DIR (default: target/). PABOC_WHEEL_PROFILE=release
# builds an optimised wheel (slower to build; the default is the dev profile,
# whose dependencies are optimised, see [profile.dev.package."*"]).
set -euo pipefail
cd "$(dirname "$0")/.."
py_start=$(date +%s)
target="${CARGO_TARGET_DIR:-$PWD/target}"
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
venv="$scratch/venv"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet -r python/requirements.txt
# The CLI binary the agreement tests compare against: PABOC_BIN, else the one
# `cargo test --workspace` built (building `-p paboc-cli` alone would resolve
# other dependency features and recompile them), else built here.
paboc_bin="${PABOC_BIN:-$target/debug/paboc}"
if [ ! -x "$paboc_bin" ]; then
    cargo build --locked -p paboc-cli --bin paboc
    paboc_bin="$target/debug/paboc"
fi
"$venv/bin/maturin" build --locked --profile "${PABOC_WHEEL_PROFILE:-dev}" \
    --manifest-path crates/python/Cargo.toml --out "$scratch/wheels" --interpreter "$venv/bin/python"
"$venv/bin/python" -m pip install --quiet "$scratch"/wheels/paboc-*.whl
# From outside the source tree, so that `import paboc` is the installed wheel.
(cd "$scratch" && PABOC_BIN="$paboc_bin" "$venv/bin/python" -m pytest -q -p no:cacheprovider "$OLDPWD/python/tests")
MPLBACKEND=Agg "$venv/bin/python" python/run_notebook.py docs/notebooks/paper.ipynb
echo "python package: wheel + pytest + notebook took $(( $(date +%s) - py_start )) s"
