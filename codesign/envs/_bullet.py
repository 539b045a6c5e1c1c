"""Small pybullet utilities shared by the pybullet environments (private module).

pybullet keeps hidden module-level state (the default client 0) and prints from C
straight to the process's stdout (``b3Printf``, ``b3Warning``, the build banner on
import, URDF parser chatter), which Python's ``warnings`` and ``logging`` cannot filter.
The helpers here keep both under control:

* :func:`quiet_stdout` redirects file descriptor 1 (optionally 2) around a noisy
  call;
* :func:`connect_direct` / :func:`disconnect` open and close one headless ``DIRECT``
  client per environment, so every call can pass ``physicsClientId`` explicitly and
  nothing touches the module-global default client;
* :func:`pybullet_data_path` resolves files shipped with ``pybullet_data`` without
  changing the client's search path.

Nothing here is specific to one environment.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator

__all__ = [
    "connect_direct",
    "disconnect",
    "is_connected",
    "pybullet",
    "pybullet_data_path",
    "quiet_stdout",
]

try:  # libc's fflush, to push C-buffered output into the redirected descriptor.
    _LIBC: ctypes.CDLL | None = ctypes.CDLL(None)
except OSError:  # pragma: no cover - non-POSIX platforms
    _LIBC = None


def _flush_c_stdio() -> None:
    if _LIBC is not None:
        with contextlib.suppress(AttributeError, OSError):
            _LIBC.fflush(None)


@contextlib.contextmanager
def quiet_stdout(enabled: bool = True, *, stderr: bool = False) -> Iterator[None]:
    """Silence everything written to file descriptor 1 (and 2) inside the block.

    C code writes to the descriptors directly, so redirecting ``sys.stdout`` is not
    enough: the descriptor itself is pointed at ``os.devnull`` and restored
    afterwards. Python's and C's buffers are flushed on both sides so that no earlier
    output is lost and no silenced output leaks out later. Works under pytest's fd
    capture too.

    Args:
        enabled: ``False`` makes the context manager a no-op (for debugging).
        stderr: Also silence descriptor 2 (pybullet's import banner goes there; its
            ``b3Printf``/``b3Warning`` chatter goes to stdout).
    """
    if not enabled:
        yield
        return
    fds = (1, 2) if stderr else (1,)
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    _flush_c_stdio()
    saved = [os.dup(fd) for fd in fds]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in fds:
            os.dup2(devnull, fd)
        yield
    finally:
        _flush_c_stdio()
        for fd, copy in zip(fds, saved, strict=True):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


with quiet_stdout(stderr=True):  # importing pybullet prints its build time from C
    import pybullet


def connect_direct() -> int:
    """Open a headless ``DIRECT`` physics client and return its id.

    Raises:
        RuntimeError: if pybullet cannot create another client.
    """
    with quiet_stdout():
        client = pybullet.connect(pybullet.DIRECT)
    if client < 0:
        raise RuntimeError("pybullet could not open a DIRECT physics client")
    return int(client)


def is_connected(client: int) -> bool:
    """True while the client id refers to an open physics client."""
    if client < 0:
        return False
    try:
        return bool(pybullet.isConnected(physicsClientId=client))
    except Exception:  # pragma: no cover - pybullet torn down at interpreter exit
        return False


def disconnect(client: int) -> None:
    """Close a physics client; a closed or invalid id is ignored."""
    if is_connected(client):
        with quiet_stdout():
            pybullet.disconnect(physicsClientId=client)


def pybullet_data_path(relative: str) -> str:
    """Absolute path of a file shipped with ``pybullet_data`` (e.g. a URDF)."""
    import pybullet_data

    path = os.path.join(pybullet_data.getDataPath(), relative)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{relative!r} is not in pybullet_data ({path})")
    return path
