#!/usr/bin/env bash
# The demo `make demo` runs: the pipeline on the shipped sample mocap, as far as it is built.
set -euo pipefail
cd "$(dirname "$0")/.."
STORE="${GMPCTL_STORE:-artifacts}"
export GMPCTL_STORE="$STORE"

echo "== profiles"
gmpctl profiles ls

echo "== retarget every sample clip (and its mirror) to the Unitree G1"
gmpctl retarget data/mocap/*.bvh --profile unitree_g1 --workers 2

echo "== the store"
gmpctl artifacts ls
gmpctl artifacts verify


echo "== naturalness of one clip against the others (its own mirror held out)"
gmpctl eval motion:unitree_g1 --clip cmu_daz_07_03 --reference motion:unitree_g1 --holdout

echo "== fit the motion prior (quick preset), the 100STYLE FW clip held aside as a baseline"
gmpctl fit-prior motion:unitree_g1 --preset quick --holdout '*FW*'

echo "== naturalness of 20 s rollouts of the prior against its training clips"
gmpctl eval prior:unitree_g1 --exclude-reference-clip '*FW*'

echo "== fit the command encoder that steers the frozen prior (quick preset)"
gmpctl fit-command prior:unitree_g1 --preset quick

echo "== the paper's protocol on generated reference motion (12 s at 0.5, 1.0, 1.5 m/s)"
gmpctl eval command:unitree_g1 --exclude-reference-clip '*FW*'

echo "== short PPO runs of the locomotion policy: GMP guidance, pure RL, gait clock, AMP (learning takes longer: see README)"
for guidance in gmp none clock amp; do
  gmpctl train command:unitree_g1 --guidance "$guidance" --num-envs 64 --max-iterations 20
done

echo "== the paper's protocol on policy rollouts, side by side (these short runs only stand briefly)"
gmpctl eval policy:unitree_g1-gmp policy:unitree_g1-none policy:unitree_g1-clock \
  policy:unitree_g1-amp --exclude-reference-clip '*FW*'

echo "== replay a retarget as video and MCAP (out/)"
mkdir -p out
gmpctl play motion:unitree_g1 --clip cmu_daz_07_03 --video out/cmu_daz_07_03.mp4 \
  --mcap out/cmu_daz_07_03.mcap
gmpctl play prior:unitree_g1 --frames 500 --video out/prior_rollout.mp4
gmpctl play command:unitree_g1 --schedule '0:0,0,0; 2:1.0,0,0; 6:1.0,0,0.3; 9:0,0,0' \
  --seconds 11 --video out/command_schedule.mp4 --mcap out/command_schedule.mcap
gmpctl play policy:unitree_g1-gmp --schedule '0:0; 1:0.5; 2:1.0; 3:1.5' --seconds 4 \
  --video out/policy_rollout.mp4 --plot out/policy_velocity_tracking.png
echo "== the pretrained run (pretrained/, 40.0 M steps on this project's 2-core CPU; it moves forward with a shuffle, not yet a natural walk): import, roll out"
# its own store: the bundle's prior and encoder were fitted with earlier quick presets
# (free bits 0.1), so they are other artifacts than the demo's above, under the same names
PRETRAINED="${STORE}-pretrained"
gmpctl artifacts import pretrained/g1-gmp-walk.tar.xz --store "$PRETRAINED"
gmpctl play policy:g1-gmp-walk --store "$PRETRAINED" \
  --schedule '0:0; 2:0.5; 7:1.0; 12:1.0,0,0.3; 17:0' --seconds 20 \
  --plot out/pretrained_tracking.png --mcap out/pretrained.mcap
echo "demo done: artifacts in $STORE; videos, MCAP logs and the tracking plots in out/"
