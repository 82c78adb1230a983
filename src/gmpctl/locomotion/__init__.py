"""The locomotion policy: MuJoCo environment, rewards, PPO training, rollouts."""
