#!/usr/bin/env bash
# One-stop set-up and entry point on Debian/Ubuntu:
#   ./run.sh demo [OUT.png]   install what is missing, render the built-in demo scene
#   ./run.sh test [ARGS...]   install what is missing, run the test suite on every core (pytest ARGS;
#                             --slow adds the slow tests, -n 0 runs in one process; each test file
#                             goes to one worker, which then compiles the file's shader variants
#                             once rather than once per worker)
#   ./run.sh bench [ARGS...]  install what is missing, run the benchmark (benchmarks/bench.py ARGS;
#                             --help lists them)
# It installs the Vulkan CPU driver (apt: mesa-vulkan-drivers) and python3-venv when absent,
# creates .venv/ and installs wgraster into it (editable) with its test tools.
set -euo pipefail
cd "$(dirname "$0")"

missing=()
dpkg -s mesa-vulkan-drivers >/dev/null 2>&1 || missing+=(mesa-vulkan-drivers)
python3 -c 'import ensurepip, venv' >/dev/null 2>&1 || missing+=(python3-venv)
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" = 0 ] || sudo="sudo"
  echo "installing system packages: ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
stamp=.venv/.wgraster-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e '.[test]'
  touch "$stamp"
fi

cmd="${1:-demo}"
shift || true
case "$cmd" in
  demo)  exec .venv/bin/wgraster render -o "${1:-demo.png}" ;;
  test)  exec .venv/bin/python -m pytest -q -n auto --dist loadfile "$@" ;;
  bench) exec .venv/bin/python benchmarks/bench.py "$@" ;;
  *) echo "usage: ./run.sh demo [OUT.png] | test [PYTEST ARGS] | bench [ARGS]" >&2; exit 2 ;;
esac
