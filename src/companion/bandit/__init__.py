"""The bandit side: Example 1's structural models and many runs of Algorithm 1 at once (Sec. 2-3)."""
