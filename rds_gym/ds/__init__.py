"""Original dynamical systems ``xdot = f(x)`` that RDS reshapes."""

from rds_gym.ds.base import DynamicalSystem
from rds_gym.ds.linear import LinearDS

__all__ = ["DynamicalSystem", "LinearDS"]
