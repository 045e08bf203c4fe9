"""H1 locomotion task on MuJoCo."""

from gad.env.config import EnvConfig
from gad.env.h1_env import H1Env

__all__ = ["EnvConfig", "H1Env"]
