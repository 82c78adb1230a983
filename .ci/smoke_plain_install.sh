#!/usr/bin/env bash
# What a user gets from a plain install: a fresh venv, `pip install .` with no extras and no
# constraints file (pip resolves every dependency itself), then every stage once on the
# shipped data, each with --json and exit 0. Only torch is named first, as the README says
# for CPU-only machines: an unpinned torch resolves to the multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
WORK="${SMOKE_DIR:-}"  # set: keep the venv and store there (to look into a failure)
if [ -z "$WORK" ]; then
  WORK="$(mktemp -d)"
  trap 'rm -rf "$WORK"' EXIT
fi
rm -rf "$WORK/store"
test -x "$WORK/venv/bin/python" || python3 -m venv "$WORK/venv"
"$WORK/venv/bin/python" -m pip install --quiet --upgrade pip
"$WORK/venv/bin/python" -m pip install --quiet "torch==2.13.0"
"$WORK/venv/bin/python" -m pip install --quiet .
G="$WORK/venv/bin/gmpctl"
export GMPCTL_STORE="$WORK/store" MUJOCO_GL="${MUJOCO_GL:-egl}" GMPCTL_PROGRESS=plain
run() {
  echo "== gmpctl $*" >&2
  "$G" "$@" --json > "$WORK/out.json"
  "$WORK/venv/bin/python" -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['ok'], d" \
    "$WORK/out.json"
}
run retarget data/mocap/*.bvh --profile unitree_g1 --workers 2
run fit-prior motion:unitree_g1 --preset quick --epochs 2 --holdout '*FW*'
run fit-command prior:unitree_g1 --preset quick --iterations 3
run train command:unitree_g1 --num-envs 16 --max-iterations 2 --threads 1
run eval policy:unitree_g1-gmp --exclude-reference-clip '*FW*'
run play policy:unitree_g1-gmp --schedule '0:0; 1:0.5' --seconds 2 \
  --video "$WORK/policy.mp4" --mcap "$WORK/policy.mcap" --plot "$WORK/tracking.png"
test -s "$WORK/policy.mp4" && test -s "$WORK/policy.mcap" && test -s "$WORK/tracking.png"
echo "plain-install smoke: every stage ran (exit 0)" >&2
