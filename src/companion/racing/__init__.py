"""The racing side: the environment, experts, basis policies, Table 2 and Algorithm 1 with PPO (Sec. 4).

Importing it registers the environment ``companion/ContextRacing-v0`` (from :mod:`companion.racing.env`).
"""

from companion.racing import env as _env  # noqa: F401  (registers the environment with gymnasium)
