"""Representation algorithms, by name: adding one is a file and a line here."""

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.algos.tcc import TCC

ALGORITHMS: dict[str, type[Algorithm]] = {
    "tcc": TCC,
    "xirl": TCC,  # the paper's name for its TCC representation
}

__all__ = ["ALGORITHMS", "Algorithm", "TCC", "VideoBatch"]
