"""Background meshing: heavy objects are meshed in a worker thread, and a timer writes the result.

The worker runs only ``polyprims.mesh`` (pure NumPy, no Blender data); everything that touches Blender
happens on the main thread, in the timer :func:`poll_jobs`, which writes a finished job's mesh when
its object still exists and still has the hash the job was made for. Jobs and their errors are kept
in :data:`operators.session.SESSION`.

Tolerance meshing reports its progress through the core's callback (``Job.progress`` then gives the
core's fraction, ``Job.message`` its message); a cancelled job's callback raises :class:`Cancelled`, which
stops the core at its next report, so the worker ends soon and the object keeps its previous mesh.
Workers still running when Python exits (quitting Blender during a job, or right after cancelling one) are
cancelled and waited for first: a worker stopped inside compiled code at interpreter shutdown aborts the
process (seen with Python 3.13: "terminate called without an active exception").
"""

import atexit
import threading
import time

import bpy

from .mesh_writer import store_mesh
from .object_shapes import CELLS_PER_SECOND, estimated_cells, mesh_job, object_hash
from .session import SESSION

#: Estimated grid cells above which meshing runs in the background (about a second of core time; tolerance
#: meshing states its estimated time in cells too, :func:`operators.object_shapes.estimated_cells`).
HEAVY_CELLS = 160**3

_RUNNING = set()
"""Every job whose worker has not ended, cancelled ones too (they are no longer in ``SESSION.jobs``)."""


class Cancelled(Exception):
    """Raised from the core's progress callback of a cancelled job: the core stops meshing."""


class Job:
    """A meshing run in a worker thread; the main thread writes its result if still wanted."""

    def __init__(self, obj, reason):
        self.name = obj.name
        self.reason = reason
        self.digest = object_hash(obj)
        self.mesh_job = mesh_job(obj)
        self.t0 = time.perf_counter()
        self.expected_s = max(estimated_cells(obj) / CELLS_PER_SECOND, 0.05)
        self.result = None
        self.error = None
        self.core_ms = 0.0
        self.cancelled = False
        self.reported = None  # the core's last (fraction, message), tolerance meshing only
        self.message = ""
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        _RUNNING.add(self)
        self.thread.start()

    def _run(self):
        t1 = time.perf_counter()
        try:
            self.result = self.mesh_job.run(progress=self._report)
        except Exception as exc:  # reported to the user by the main thread (Cancelled: dropped)
            self.error = exc
        self.core_ms = 1000 * (time.perf_counter() - t1)
        self.done.set()
        _RUNNING.discard(self)

    def _report(self, fraction, message):
        """Take the core's progress report (worker thread), or stop the core when the job was cancelled."""
        if self.cancelled:
            raise Cancelled(f"{self.name}: meshing cancelled")
        if self.mesh_job.tolerance is not None:  # on a grid the core reports only its start and end
            self.reported = (float(fraction), str(message))
            self.message = str(message)

    def progress(self):
        """Fraction 0..0.99: the core's own when it reports (tolerance meshing), else elapsed versus expected time."""
        if self.reported is not None:
            return min(max(self.reported[0], 0.0), 0.99)
        return min((time.perf_counter() - self.t0) / self.expected_s, 0.99)

    def apply(self):
        """Write the result into the object when it is still current; returns a message or None."""
        obj = bpy.data.objects.get(self.name)
        if self.cancelled or obj is None:
            return None
        if self.error is not None:
            return f"{self.name}: {self.error}"
        if object_hash(obj) != self.digest:
            return None  # the object changed meanwhile; a newer job takes over
        store_mesh(
            obj,
            self.result,
            self.digest,
            t0=self.t0,
            core_ms=self.core_ms,
            reason=self.reason,
            accuracy=self.mesh_job.accuracy,
        )
        return None


def start_job(obj, reason="background"):
    """Start (or restart) meshing ``obj`` in the background; the timer writes the result."""
    old = SESSION.jobs.get(obj.name)
    if old is not None:
        old.cancelled = True
    job = Job(obj, reason)
    SESSION.jobs[obj.name] = job
    SESSION.job_errors.pop(obj.name, None)
    if not bpy.app.timers.is_registered(poll_jobs):
        bpy.app.timers.register(poll_jobs, first_interval=0.05)
    return job


def cancel_job(name):
    """Cancel the background meshing of object ``name`` (its result will be discarded)."""
    job = SESSION.jobs.pop(name, None)
    if job is not None:
        job.cancelled = True
    return job is not None


class WatchedJobs:
    """What a modal operator needs to watch background jobs: the timer, the progress bar and the status text.

    A mixin for ``bpy.types.Operator`` classes: :meth:`watch` starts watching the jobs named, :meth:`slowest`
    updates the progress bar on each timer event (None once every job has ended), :meth:`unwatch` removes
    the timer and the progress, :meth:`cancel_jobs` and :meth:`job_errors` act on the jobs watched.
    :meth:`modal` is the loop of an operator that only meshes; :meth:`on_cancel` is what Esc does besides.
    """

    _timer = None
    _names = ()
    cancel_text = "meshing cancelled; the previous mesh is kept"

    def on_cancel(self, context):
        """Undo what the operator did besides starting the jobs, on Esc (nothing by default)."""

    def modal(self, context, event):
        """Update the progress on the timer, cancel on Esc, report when the jobs are done."""
        if event.type == "ESC":
            self.cancel_jobs()
            self.unwatch(context)
            self.on_cancel(context)
            self.report({"WARNING"}, self.cancel_text)
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        slowest = self.slowest(context)
        if slowest is not None:
            if slowest.message:
                context.workspace.status_text_set(f"Meshing {slowest.name}: {slowest.message} … Esc to cancel")
            return {"RUNNING_MODAL"}
        self.unwatch(context)
        errors = self.job_errors()
        if errors:
            self.report({"ERROR"}, "; ".join(errors))
            return {"CANCELLED"}
        return {"FINISHED"}

    def watch(self, context, names, text):
        """Watch the jobs ``names`` with ``text`` in the status bar; return the modal operator's state."""
        self._names = tuple(names)
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0, 100)
        context.workspace.status_text_set(text)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def slowest(self, context):
        """Return the job least far on among those still running, after showing its progress, or None."""
        jobs = [SESSION.jobs[n] for n in self._names if n in SESSION.jobs]
        if not jobs:
            return None
        job = min(jobs, key=lambda j: j.progress())
        context.window_manager.progress_update(int(100 * job.progress()))
        return job

    def unwatch(self, context):
        """Remove the timer, the progress bar and the status text."""
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def cancel_jobs(self):
        """Cancel every job watched."""
        for name in self._names:
            cancel_job(name)

    def job_errors(self):
        """Return (and clear) the errors of the jobs watched."""
        return [SESSION.job_errors.pop(n) for n in self._names if n in SESSION.job_errors]


def poll_jobs():
    """Timer: write the results of finished jobs (errors go to the object and ``SESSION.job_errors``)."""
    for name, job in list(SESSION.jobs.items()):
        if job.done.is_set():
            SESSION.jobs.pop(name, None)
            try:
                msg = job.apply()
            except Exception as exc:  # never let a traceback escape a timer
                msg = f"{name}: writing the mesh failed: {exc}"
            if msg:
                SESSION.job_errors[name] = msg
                obj = bpy.data.objects.get(name)
                if obj is not None and obj.library is None:
                    obj.polyprim.last_message = msg
    return 0.1 if SESSION.jobs else None


def wait_jobs(timeout=60.0):
    """Block until all background jobs (cancelled ones too) finished and were applied (for scripts and tests)."""
    end = time.perf_counter() + timeout
    for job in list(SESSION.jobs.values()) + list(_RUNNING):
        job.done.wait(max(end - time.perf_counter(), 0))
    poll_jobs()


def stop_workers(timeout=10.0):
    """Cancel every job and wait (up to ``timeout`` seconds in all) for the workers to end."""
    for name in list(SESSION.jobs):
        cancel_job(name)
    end = time.perf_counter() + timeout
    for job in list(_RUNNING):
        job.cancelled = True
        job.thread.join(max(end - time.perf_counter(), 0))


def register_handlers():
    """Wait for the workers when Python exits (module docstring)."""
    atexit.register(stop_workers)


def unregister_handlers():
    """Cancel every background job, wait for the workers, and stop the timer."""
    atexit.unregister(stop_workers)
    stop_workers()
    if bpy.app.timers.is_registered(poll_jobs):
        bpy.app.timers.unregister(poll_jobs)
