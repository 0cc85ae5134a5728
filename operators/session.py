"""The add-on's runtime state in one object: background jobs, their errors, the remesh log, the pause flag.

Nothing here is saved in a .blend file: it lives as long as the add-on is loaded in this Blender
process. :data:`SESSION` is the one instance; the modules that mesh (``remesh``, ``jobs``, ``live``)
read and change it, and tests and benchmarks inspect it.
"""

import collections
import contextlib

#: How many remeshes the log keeps (the newest).
LOG_LENGTH = 1000


class Session:
    """Runtime state of the add-on in this Blender process.

    Attributes
    ----------
    jobs : dict of str to operators.jobs.Job
        Background meshing runs in progress, by object name.
    job_errors : dict of str to str
        Object name -> message of its last background job that failed (read by the modal operator).
    log : collections.deque of (str, str)
        ``(object name, reason)`` of the latest remeshes, oldest first, at most :data:`LOG_LENGTH`.
    remeshes : int
        Remeshes written since the add-on was loaded (the log forgets; this counts on).
    busy : bool
        True while the live handler must do nothing: inside :meth:`paused`, and while it runs itself.
    top_jobs : dict
        ``(object name, hash) -> (MeshJob, solids by name)`` of the last top result whose operands were
        meshed (:func:`operators.object_shapes.top_job`): its operands are meshed one after the other.
    """

    def __init__(self):
        self.top_jobs = {}
        self.jobs = {}
        self.job_errors = {}
        self.log = collections.deque(maxlen=LOG_LENGTH)
        self.remeshes = 0
        self.busy = False

    def record(self, name, reason):
        """Count one remesh of object ``name`` (``reason``: 'live', 'operator', 'import', ...)."""
        self.log.append((name, reason))
        self.remeshes += 1

    @contextlib.contextmanager
    def paused(self):
        """Context manager: the live handler does nothing inside (operators that mesh explicitly use it).

        Examples
        --------
        >>> session = Session()
        >>> with session.paused():
        ...     session.busy
        True
        >>> session.busy
        False
        """
        was, self.busy = self.busy, True
        try:
            yield self
        finally:
            self.busy = was


SESSION = Session()
