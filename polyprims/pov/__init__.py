"""POV-Ray SDL import and export: ``loads``/``load`` read scenes, ``dumps`` writes them back."""

from .directives import ParseProgress
from .parser import load, loads
from .scene import Scene
from .writer import dumps

__all__ = ["loads", "load", "dumps", "Scene", "ParseProgress"]
