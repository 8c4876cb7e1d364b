#!/usr/bin/env bash
# The training runs behind the shipped policies (not part of the tests), one after the other.
# Each writes a run folder under runs/; scripts/ship_policies.py copies the model, its
# normalisation statistics, config and evaluation history into agents/policies/<name>/.
set -euo pipefail
cd "$(dirname "$0")/.."
train() { /usr/bin/time -f "$1: %e s wall" python -m agents.training.train "${@:2}" --seed 0 --no-progress; }
train ppo --algo ppo --config configs/ppo.yml --out runs/ppo-main --eval-freq 100000 --force
train ppo-undamped --algo ppo --config configs/ppo_undamped.yml --out runs/ppo-undamped --eval-freq 100000 --force
train sac --algo sac --config configs/sac_native.yml --out runs/sac-main --eval-freq 5000 --force
train sac-undamped --algo sac --config configs/sac_undamped.yml --out runs/sac-undamped --eval-freq 5000 --force
python scripts/ship_policies.py ppo=runs/ppo-main ppo-undamped=runs/ppo-undamped sac=runs/sac-main sac-undamped=runs/sac-undamped
