"""Map refiners: turn a probability map into the 0/1 map the planner uses (interfaces.MapRefiner).

``threshold`` (the paper's p >= 0.1), ``hopfield`` (the paper's block refinement with a safety rule:
never opens a passage) and ``morphology`` (opening/closing baseline). Built by name through the registry:
``registry.create("refiner", {"type": "hopfield"}, ctx)``. See docs/refinement.md.
"""

from .hopfield import HopfieldParams, HopfieldRefiner, HopfieldResult, make_hopfield
from .morphology import MorphologyParams, MorphologyRefiner, make_morphology
from .threshold import ThresholdParams, ThresholdRefiner, make_threshold

__all__ = [
    "HopfieldParams",
    "HopfieldRefiner",
    "HopfieldResult",
    "MorphologyParams",
    "MorphologyRefiner",
    "ThresholdParams",
    "ThresholdRefiner",
    "make_hopfield",
    "make_morphology",
    "make_threshold",
]
