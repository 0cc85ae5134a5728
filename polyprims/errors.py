"""Exceptions that reach users: every message names the parameter and its range, or file:line:col."""


class PolyprimsError(ValueError):
    """Bad input to polyprims: the message says which parameter and what is allowed."""


class PovSyntaxError(PolyprimsError):
    """An error in POV-Ray SDL text, located at ``filename:line:col``.

    Parameters
    ----------
    message : str
        What is wrong, in words.
    filename : str or None
        The file the text came from (``"<string>"`` when parsed from a string).
    line, col : int
        1-based position of the offending token.
    """

    def __init__(self, message, filename=None, line=0, col=0):
        self.message = message
        self.filename = filename or "<string>"
        self.line = int(line)
        self.col = int(col)
        super().__init__(str(self))

    def __str__(self):
        """Return ``file:line:col: error: message``."""
        return f"{self.filename}:{self.line}:{self.col}: error: {self.message}"

    def __reduce__(self):
        """Pickle with the position (exceptions cross process boundaries)."""
        return (type(self), (self.message, self.filename, self.line, self.col))
