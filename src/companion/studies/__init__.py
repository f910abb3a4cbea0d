"""Studies beyond the paper: where the bounds help (bandit and racing maps), the learner's ceiling, the fine-tuning search, the printed forms that fail (errata)."""
