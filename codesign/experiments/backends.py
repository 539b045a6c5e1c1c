"""Where units run: a local process pool (the default), this process, or Ray tasks.

A backend takes a unit and the results root, runs :func:`execute_unit` somewhere else
than the runner's process, and hands back its outcome, a small dict:
``{"key", "status": "ran" | "skipped" | "failed" | "crashed", "error", "traceback",
"wall_time_s"}``. ``"crashed"`` means the process running the unit died (a segfault,
the OOM killer): the runner retries such a unit alone once before it gives up.

* :class:`LocalBackend`: ``concurrent.futures.ProcessPoolExecutor`` with the ``spawn``
  start method (no forked torch or simulator state), ``max_workers`` processes reused
  across units; a dead worker breaks the pool, which is rebuilt for the next unit.
* :class:`InlineBackend` (``"inline"``): one unit after another in the caller's own
  process, like a ``DataLoader`` with ``num_workers=0``: no worker start-up (a spawned
  worker imports torch, TorchRL and BoTorch first, 7-10 s on this 2-core box), and
  breakpoints, profilers and tracebacks reach into the unit. The unit runs with one
  torch thread, as in a worker, and the caller's torch thread count and global RNG
  states (``random``, NumPy, torch) are put back afterwards; a unit that kills the
  interpreter (a segfault) takes the caller with it, so long runs are better off in a
  pool.
* :class:`RayBackend` (the optional ``ray`` extra, imported only here and only when
  chosen): each unit one ``ray.remote`` task reserving ``unit.cpus`` CPUs, on an
  existing cluster (``address``) or on a local Ray it starts bound to loopback with
  the dashboard off, in a temporary folder, with token auth off unless the user set
  ``RAY_AUTH_MODE``, and shuts down at the end. On a cluster the results root must be
  a path every node sees (a shared file system).

Every unit runs under an exclusive lock on ``<root>/.locks/<key>.lock`` (``flock``,
released by the kernel when the process ends, so a crash never leaves it stale): a
second runner on the same results tree fails that unit at once with
:class:`UnitBusyError` instead of computing it twice into the same files.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import multiprocessing as mp
import os
import shutil
import signal
import sys
import tempfile
import time
import traceback
from collections.abc import Iterator
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, Protocol

from codesign.experiments.units import Unit

try:
    import fcntl
except ImportError:  # not POSIX: units run without locks (best effort)
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "BACKENDS",
    "Backend",
    "InlineBackend",
    "LocalBackend",
    "RayBackend",
    "UnitBusyError",
    "check_backend",
    "execute_unit",
    "held_unit_locks",
    "make_backend",
]

log = logging.getLogger(__name__)

BACKENDS: tuple[str, ...] = ("local", "inline", "ray")
Outcome = dict[str, Any]


class UnitBusyError(RuntimeError):
    """Another process holds the unit's lock (a second runner on the same tree)."""


def unit_lock_path(root: Path, key: str) -> Path:
    """The lock file of the unit ``key`` under the results root."""
    return root / ".locks" / f"{key}.lock"


def _try_lock(fh: Any) -> str | None:
    """Take ``fh``'s exclusive flock; None if taken, else the holder it names.

    Retries for ~0.2 s: :func:`held_unit_locks` probes by taking a lock for an instant,
    and a unit starting in that instant must not be refused.
    """
    for attempt in range(5):
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return None
        except BlockingIOError:
            if attempt < 4:
                time.sleep(0.05)
    fh.seek(0)
    return fh.read().strip() or "unknown"


@contextlib.contextmanager
def unit_lock(root: Path, key: str) -> Iterator[None]:
    """Hold the unit's exclusive lock while the block runs.

    Raises:
        UnitBusyError: another process holds it.
    """
    if fcntl is None:
        yield
        return
    path = unit_lock_path(root, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+") as fh:
        if (holder := _try_lock(fh)) is not None:
            raise UnitBusyError(
                f"unit {key} is being run by another process ({holder}; lock {path}): "
                "run one runner per results tree at a time, or wait for it and rerun"
            )
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {os.uname().nodename}\n")
        fh.flush()
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def held_unit_locks(root: Path) -> dict[str, str]:
    """The units other processes are running in the results tree now: key -> holder."""
    if fcntl is None:
        return {}
    held: dict[str, str] = {}
    base = root / ".locks"
    for path in sorted(base.rglob("*.lock")) if base.is_dir() else []:
        with contextlib.suppress(OSError), open(path, "a+") as fh:
            if (holder := _try_lock(fh)) is not None:
                held[str(path.relative_to(base))[: -len(".lock")]] = holder
            else:
                fcntl.flock(fh, fcntl.LOCK_UN)
    return held


def execute_unit(unit: Unit, root: str) -> Outcome:
    """Run one unit (in a worker process) and report what happened; never raises."""
    t0 = time.perf_counter()
    try:
        import torch

        # Units run side by side: one intra-op thread each unless the unit asks for
        # more (training sets its config's torch_threads itself).
        torch.set_num_threads(1)
        with unit_lock(Path(root), unit.key):
            ran = unit.run(Path(root))
        status, error, tb = ("ran" if ran else "skipped"), None, None
    except Exception as exc:  # reported to the runner, which carries on
        status, error, tb = (
            "failed",
            f"{type(exc).__name__}: {exc}",
            traceback.format_exc(),
        )
    return {
        "key": unit.key,
        "status": status,
        "error": error,
        "traceback": tb,
        "wall_time_s": round(time.perf_counter() - t0, 3),
    }


def _crashed(unit_key: str, why: str) -> Outcome:
    return {
        "key": unit_key,
        "status": "crashed",
        "error": why,
        "traceback": None,
        "wall_time_s": None,
    }


class Backend(Protocol):
    """What the runner needs from a backend."""

    #: Units the runner keeps in flight at once.
    slots: int

    def submit(self, unit: Unit, root: Path) -> Any:
        """Start ``unit``; returns a hashable handle."""

    def wait(self, handles: list[Any]) -> list[Any]:
        """Block until at least one handle is done; return the done ones."""

    def outcome(self, handle: Any, unit: Unit) -> Outcome:
        """The outcome of a done handle (crashes reported, not raised)."""

    def close(self) -> None:
        """Release workers (and a Ray started by the backend)."""


def _init_worker() -> None:
    # Die with the runner: a killed runner must not leave a worker writing into the
    # results tree while a rerun resumes the same unit (Linux only; best effort).
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except OSError:
            pass
    # Keep the runner's stdout for its report: what a unit prints (pybullet's banner,
    # library logs) goes to stderr.
    try:
        sys.stdout.flush()
        os.dup2(2, 1)
    except OSError:
        pass
    logging.basicConfig(
        level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s"
    )


class LocalBackend:
    """A pool of ``max_workers`` spawned processes on this machine.

    Args:
        max_workers: Processes (units running at once), >= 1.
    """

    def __init__(self, max_workers: int = 1) -> None:
        if (
            isinstance(max_workers, bool)
            or not isinstance(max_workers, int)
            or max_workers < 1
        ):
            raise ValueError(
                f"max_workers must be an integer >= 1, got {max_workers!r}"
            )
        self.slots = max_workers
        self._pool: cf.ProcessPoolExecutor | None = None

    def _executor(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(
                max_workers=self.slots,
                mp_context=mp.get_context("spawn"),
                initializer=_init_worker,
            )
        return self._pool

    def submit(self, unit: Unit, root: Path) -> cf.Future[Outcome]:
        try:
            return self._executor().submit(execute_unit, unit, str(root))
        except BrokenProcessPool:
            self._discard()
            return self._executor().submit(execute_unit, unit, str(root))

    def wait(self, handles: list[Any]) -> list[Any]:
        done, _ = cf.wait(handles, return_when=cf.FIRST_COMPLETED)
        return list(done)

    def outcome(self, handle: Any, unit: Unit) -> Outcome:
        try:
            return handle.result()
        except BrokenProcessPool as exc:
            # Every unit in flight sees this when one worker dies; the pool is rebuilt
            # for the next submission.
            self._discard()
            return _crashed(unit.key, f"worker process died ({exc})")

    def _discard(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


@contextlib.contextmanager
def _stdout_to_stderr() -> Iterator[None]:
    """What a unit prints goes to stderr, as in a worker (the runner's stdout is for its
    report): ``sys.stdout`` and, where there is one, file descriptor 1 (C libraries and
    handlers bound to the process's stdout write there)."""

    def flush() -> None:  # what is buffered goes where it was written for
        for stream in (sys.stdout, sys.__stdout__):
            with contextlib.suppress(Exception):
                stream.flush()  # type: ignore[union-attr]

    flush()
    saved: int | None = None
    with contextlib.suppress(OSError):
        saved = os.dup(1)
        os.dup2(2, 1)
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        flush()
        if saved is not None:
            os.dup2(saved, 1)
            os.close(saved)


class InlineBackend:
    """Units one after another in this process (see the module's docstring)."""

    slots = 1

    def submit(self, unit: Unit, root: Path) -> cf.Future[Outcome]:
        import random

        import numpy as np
        import torch

        threads = torch.get_num_threads()
        # The legacy global NumPy stream is the caller's state a unit may draw from.
        py_state, np_state = random.getstate(), np.random.get_state()  # noqa: NPY002
        future: cf.Future[Outcome] = cf.Future()
        try:
            with _stdout_to_stderr(), torch.random.fork_rng(devices=[]):
                future.set_result(execute_unit(unit, str(root)))
        finally:
            torch.set_num_threads(threads)
            random.setstate(py_state)
            np.random.set_state(np_state)  # noqa: NPY002
        return future

    def wait(self, handles: list[Any]) -> list[Any]:
        return list(handles)  # submit returns done futures

    def outcome(self, handle: Any, unit: Unit) -> Outcome:
        return handle.result()

    def close(self) -> None:
        pass


class RayBackend:
    """Each unit a Ray task, on an existing cluster or on a local Ray started here.

    Args:
        max_workers: CPUs of the local Ray (ignored with ``address``).
        address: An existing cluster (``"ray://host:10001"``, ``"host:6379"``, or
            ``"auto"`` for ``RAY_ADDRESS`` / the latest ``ray start`` here);
            ``None`` starts a new local Ray bound to 127.0.0.1.
        temp_dir: Ray's session folder for a local Ray; ``None``: a new temporary
            folder, removed at :meth:`close` (Ray's socket paths must stay short).

    Raises:
        ImportError: Ray is not installed (``pip install 'codesign[ray]'``).
    """

    def __init__(
        self,
        max_workers: int = 1,
        *,
        address: str | None = None,
        temp_dir: str | Path | None = None,
    ) -> None:
        try:
            import ray
        except ImportError as exc:
            raise ImportError(
                "the ray backend needs Ray: pip install 'codesign[ray]' (or "
                "-c constraints.txt 'ray[default]'), or use backend='local'"
            ) from exc
        self._ray = ray
        self._started = False
        self._temp: str | None = None
        if ray.is_initialized():
            log.info("using the Ray session already initialised in this process")
        elif address is not None:
            ray.init(address=address, log_to_driver=False)
        else:
            os.environ.setdefault("RAY_AUTH_MODE", "disabled")
            os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
            if temp_dir is None:
                self._temp = tempfile.mkdtemp(prefix="codesign-ray-")
            t0 = time.perf_counter()
            try:
                ray.init(
                    # "local": a new instance even if RAY_ADDRESS or a `ray start`
                    # cluster on this machine would otherwise be joined.
                    address="local",
                    num_cpus=max_workers,
                    include_dashboard=False,
                    _node_ip_address="127.0.0.1",
                    _temp_dir=str(temp_dir) if temp_dir is not None else self._temp,
                    # Results travel as files; the object store only carries the
                    # small outcome dicts.
                    object_store_memory=256 * 1024**2,
                    log_to_driver=False,
                )
            except BaseException:
                self.close()
                raise
            self._started = True
            log.info(
                "started a local Ray (%d CPUs) in %.1f s",
                max_workers,
                time.perf_counter() - t0,
            )
        cpus = int(ray.cluster_resources().get("CPU", max_workers))
        self.slots = max(1, cpus)
        self._remote = ray.remote(max_retries=0)(execute_unit)

    def submit(self, unit: Unit, root: Path) -> Any:
        cpus = min(unit.cpus, self.slots)
        return self._remote.options(num_cpus=cpus).remote(unit, str(root))

    def wait(self, handles: list[Any]) -> list[Any]:
        done, _ = self._ray.wait(handles, num_returns=1)
        return list(done)

    def outcome(self, handle: Any, unit: Unit) -> Outcome:
        from ray import exceptions as rex

        try:
            return self._ray.get(handle)
        except (rex.WorkerCrashedError, rex.NodeDiedError, rex.OutOfMemoryError) as exc:
            return _crashed(unit.key, f"{type(exc).__name__}: {exc}")
        except rex.RayError as exc:
            return {
                "key": unit.key,
                "status": "failed",
                "error": f"{type(exc).__name__}: {exc}",
                "traceback": None,
                "wall_time_s": None,
            }

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False
        if self._temp is not None:
            shutil.rmtree(self._temp, ignore_errors=True)
            self._temp = None


def check_backend(name: str, max_workers: int, ray_address: str | None) -> None:
    """Validate a backend choice before any work starts.

    Raises:
        ValueError: an unknown backend, ``max_workers`` < 1 (or > 1 inline), or an
            address without Ray; the message says what to pass.
    """
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; choose one of {list(BACKENDS)}")
    if (
        isinstance(max_workers, bool)
        or not isinstance(max_workers, int)
        or max_workers < 1
    ):
        raise ValueError(f"max_workers must be an integer >= 1, got {max_workers!r}")
    if name == "inline" and max_workers != 1:
        raise ValueError(
            "the inline backend runs one unit at a time: pass max_workers=1 "
            f"(got {max_workers!r}), or backend='local' for a pool"
        )
    if ray_address is not None and name != "ray":
        raise ValueError("ray_address needs backend='ray'")


def make_backend(
    name: str, max_workers: int = 1, *, ray_address: str | None = None
) -> LocalBackend | InlineBackend | RayBackend:
    """A backend by name (one of :data:`BACKENDS`); see :func:`check_backend`."""
    check_backend(name, max_workers, ray_address)
    if name == "local":
        return LocalBackend(max_workers)
    if name == "inline":
        return InlineBackend()
    return RayBackend(max_workers, address=ray_address)
