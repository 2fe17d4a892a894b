"""Demonstrations: the LASA Handwriting dataset and the paper's synthetic demonstrations."""

from rds_gym.data import lasa, synthetic
from rds_gym.data.demonstration import Demonstration

__all__ = ["Demonstration", "lasa", "synthetic"]
