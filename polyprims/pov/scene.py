"""The result of parsing a POV-Ray scene."""

from dataclasses import dataclass, field

__all__ = ["Scene"]


@dataclass
class Scene:
    """A parsed POV-Ray scene.

    Attributes
    ----------
    objects : list of Shape
        The top-level objects, in file order.
    declared : dict of str to Shape
        Every object ``#declare``'d in the global symbol table when parsing ended (includes such as
        ``shapesq.inc`` contribute theirs), by name.
    warnings : list of str
        ``"file:line:col: message"`` for each construct that was skipped, and ``#debug``/``#warning`` text.
    declared_in : dict of str to str
        For each name of ``declared``, the file (as the parser was given it or found it) of its declaration.
    camera : tuple of 3 floats or None
        The location of the scene's camera (its last ``camera { }`` statement), POV coordinates; None when
        there is no camera statement (POV-Ray's default camera is at the origin) or its location depends
        on a value polyprims cannot compute (a warning says so).
    """

    objects: list = field(default_factory=list)
    declared: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    declared_in: dict = field(default_factory=dict)
    camera: tuple | None = None
