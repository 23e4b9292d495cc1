#!/usr/bin/env bash
# A real install: build the wheel, install it into a clean venv outside the checkout, and run wormopt
# from a folder that is not the checkout (the config must come from inside the package).
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
python="${PYTHON:-python3}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$repo/.venv/bin/pip" wheel --quiet --no-deps --wheel-dir "$work/dist" "$repo"
"$python" -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --upgrade pip
"$work/venv/bin/pip" install --quiet torch==2.13.0  # the CPU build first, as the Makefile does
"$work/venv/bin/pip" install --quiet "$work"/dist/wormopt-*.whl
mkdir "$work/elsewhere"
cd "$work/elsewhere"
tiny=(sim.warmup_cycles=1 sim.measure_cycles=1 env.n_envs=4 env.horizon=4 ppo.n_steps=8 ppo.batch_size=16
      ppo.n_epochs=2 ppo.total_timesteps=32)
"$work/venv/bin/wormopt" oracle budget=2 hydra.run.dir=runs/oracle
test "$(wc -l < runs/oracle/oracle.csv)" -eq 56  # header + C(11,2) configurations
"$work/venv/bin/wormopt" sweep budget=2,3 "${tiny[@]}" hydra.sweep.dir=runs/sweep
for job in 0 1; do
  grep -q '"status": "done"' "runs/sweep/$job/result.json"
done
# the policy shipped inside the package designs a problem with no pretraining
"$work/venv/bin/wormopt" search method=policy budget=2 method.max_evaluations=4 sim.warmup_cycles=1 \
  sim.measure_cycles=1 hydra.run.dir=runs/policy
grep -q '"method": "policy"' runs/policy/result.json
echo "wheel check: oracle, a 2-job sweep and the shipped policy ran from the installed wheel"
