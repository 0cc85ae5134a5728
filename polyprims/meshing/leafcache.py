"""A small least-recently-used cache of meshed CSG leaves, limited by the bytes it holds.

:func:`polyprims.meshing.csg.mesh_tree` keys each leaf solid by everything its mesh depends on (polynomial
coefficients, transform, inverse, bounds, resolution and mesher options), so that remeshing a tree
after one leaf changed meshes only that leaf again.
"""

from collections import OrderedDict
from threading import Lock

DEFAULT_MAX_BYTES = 256 << 20


class LeafCache:
    """Least-recently-used mapping with a byte budget.

    Parameters
    ----------
    max_bytes : int, keyword-only
        Upper bound on the sum of the sizes given to :meth:`put`; the oldest entries are dropped
        first. An entry larger than the whole budget is not stored at all.

    Examples
    --------
    >>> c = LeafCache(max_bytes=10)
    >>> c.put("a", 1, nbytes=6); c.put("b", 2, nbytes=6)
    >>> c.get("a") is None, c.get("b")
    (True, 2)
    """

    def __init__(self, *, max_bytes=DEFAULT_MAX_BYTES):
        if max_bytes < 0:
            raise ValueError(f"max_bytes must be >= 0, got {max_bytes!r}")
        self.max_bytes = int(max_bytes)
        self._items = OrderedDict()
        self._bytes = 0
        self._lock = Lock()
        self.hits = 0
        self.misses = 0

    def __len__(self):
        """Return the number of entries."""
        return len(self._items)

    @property
    def nbytes(self):
        """Bytes currently held (as declared by :meth:`put`)."""
        return self._bytes

    def get(self, key):
        """Return the value stored under ``key`` (now the most recently used), or None."""
        with self._lock:
            item = self._items.get(key)
            if item is None:
                self.misses += 1
                return None
            self._items.move_to_end(key)
            self.hits += 1
            return item[0]

    def put(self, key, value, *, nbytes):
        """Store ``value`` under ``key``, declaring its size ``nbytes``; evict the oldest to fit."""
        with self._lock:
            old = self._items.pop(key, None)
            if old is not None:
                self._bytes -= old[1]
            if nbytes > self.max_bytes:
                return
            self._items[key] = (value, int(nbytes))
            self._bytes += int(nbytes)
            while self._bytes > self.max_bytes:
                _, (_, size) = self._items.popitem(last=False)
                self._bytes -= size

    def values(self):
        """Return the stored values, least recently used first (a snapshot list)."""
        with self._lock:
            return [value for value, _ in self._items.values()]

    def clear(self):
        """Drop everything and reset the hit counters."""
        with self._lock:
            self._items.clear()
            self._bytes = 0
            self.hits = self.misses = 0


default_cache = LeafCache()
