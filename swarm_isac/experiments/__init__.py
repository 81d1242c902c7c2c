"""The paper's experiments as data, the rollout runner, replay and plots."""
