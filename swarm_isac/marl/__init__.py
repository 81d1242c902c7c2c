"""Training only: HAPPO and its C-HAPPO variants, rollouts, curriculum, checkpoints."""
