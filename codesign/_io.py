"""Small file and provenance helpers shared by the policy, optimiser and experiment
layers (standard library only, so :mod:`codesign.bo` may use them too)."""

from __future__ import annotations

import functools
import json
import logging
import os
import platform
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import IO, Any

__all__ = [
    "KERNEL_ENV",
    "KERNEL_ENV_UNSEEN",
    "KERNEL_FIELDS",
    "STACK",
    "atomic_write",
    "atomic_write_json",
    "git_dirty",
    "git_revision",
    "kernel_mismatch",
    "package_versions",
    "platform_info",
    "warn_if_kernels_moved",
]

#: The packages whose versions are recorded with every result and checkpoint.
STACK: tuple[str, ...] = (
    "codesign",
    "torch",
    "torchrl",
    "tensordict",
    "numpy",
    "scipy",
    "gymnasium",
    "pymunk",
    "pybullet",
    "botorch",
    "gpytorch",
    "ax-platform",
)


def package_versions(packages: Sequence[str] = STACK) -> dict[str, str]:
    """Python's version and each package's (``"missing"`` if not installed)."""
    out = {"python": platform.python_version()}
    for name in packages:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "missing"
    return out


#: Environment variables that steer which numerical kernels the stack runs, recorded
#: by :func:`platform_info` where set (docs/reproduction.md, "What moves a run").
KERNEL_ENV = (
    "ATEN_CPU_CAPABILITY",
    "MKL_CBWR",
    "MKL_ENABLE_INSTRUCTIONS",
    "MKL_NUM_THREADS",
    "OPENBLAS_CORETYPE",
    "OPENBLAS_L2_SIZE",
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
)


def platform_info() -> dict[str, Any]:
    """The machine a result was computed on: OS, CPU model (with its family, model
    and stepping numbers where Linux gives them: a virtual machine's model name can
    be as vague as "AMD EPYC"), core count, torch's CPU kernels (its SIMD level and
    BLAS) if torch is loaded, and the loaded BLAS libraries with the kernels each
    chose (OpenBLAS's core type, for numpy and scipy), and those of
    :data:`KERNEL_ENV` that are set.

    Results are bit-identical from run to run on one machine, but floating-point
    kernels differ between CPUs, so another machine can move an optimiser's
    trajectory in its later digits (docs/reproduction.md); this says which it was.
    """
    info: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                key = key.strip()
                if not key:  # the first processor's block ends here
                    break
                if key in ("model name", "cpu family", "model", "stepping"):
                    info[key] = value.strip()
    except OSError:
        pass
    out: dict[str, Any] = {
        "system": platform.system(),
        "machine": platform.machine(),
        "cpu": info.get("model name") or platform.processor() or "",
        "cpu_count": os.cpu_count(),
    }
    if "cpu family" in info:
        out["cpu_id"] = "family {} model {} stepping {}".format(
            info["cpu family"], info.get("model", "?"), info.get("stepping", "?")
        )
    torch = sys.modules.get("torch")
    if torch is not None:
        out["torch_cpu_capability"] = torch.backends.cpu.get_cpu_capability()
        out["torch_blas"] = "mkl" if torch.backends.mkl.is_available() else "other"
    steering = {k: os.environ[k] for k in KERNEL_ENV if k in os.environ}
    if steering:
        out["kernel_env"] = steering
    try:  # numpy's and scipy's BLAS pick their kernels by CPU too (OpenBLAS's core)
        from threadpoolctl import threadpool_info

        out["blas"] = sorted(
            {
                " ".join(str(i.get(k) or "?") for k in ("internal_api", "version"))
                + f" ({i.get('architecture') or '?'})"
                for i in threadpool_info()
                if i.get("user_api") == "blas"
            }
        )
    except ImportError:  # a dependency of botorch, but not of this module
        pass
    return out


#: The variables of :data:`KERNEL_ENV` whose effect no other field of
#: :func:`platform_info` shows (MKL's code path; OpenBLAS's core type shows in
#: ``blas``, torch's SIMD level in ``torch_cpu_capability``).
KERNEL_ENV_UNSEEN = ("MKL_CBWR", "MKL_ENABLE_INSTRUCTIONS")

#: The fields of :func:`platform_info` that decide which numerical kernels a run uses.
#: ``cpu_id`` is not one: two of the project's VMs, family 26 and an older one, ran
#: the same kernels and gave bit-identical runs (docs/reproduction.md).
KERNEL_FIELDS = (
    "cpu",
    "torch_cpu_capability",
    "torch_blas",
    "blas",
    "kernel_env",
)


def kernel_mismatch(
    recorded: dict[str, Any], current: dict[str, Any] | None = None
) -> list[str]:
    """The :data:`KERNEL_FIELDS` in which a record's platform and this machine's
    (``current``, default :func:`platform_info`) differ; ``[]`` for a record made
    before platforms were recorded (``{}``).

    A field the record lacks (made before it was recorded) is not a difference, nor
    is a BLAS library listed on one side only (it may not have been loaded yet); the
    same library with other kernels is. Of ``kernel_env`` only
    :data:`KERNEL_ENV_UNSEEN` count: the other variables show in the kernels the
    other fields name.
    """
    if not recorded:
        return []
    current = platform_info() if current is None else current
    out = []
    for key in KERNEL_FIELDS:
        a, b = recorded.get(key), current.get(key)
        if key == "blas":
            if a is None or b is None:
                continue
            libs_a = dict(_blas_parts(x) for x in a)
            libs_b = dict(_blas_parts(x) for x in b)
            if any(libs_a[lib] != libs_b[lib] for lib in libs_a.keys() & libs_b.keys()):
                out.append(key)
        elif key == "kernel_env":
            if "blas" not in recorded:  # recorded before kernel_env was
                continue
            unseen_a = {k: v for k, v in (a or {}).items() if k in KERNEL_ENV_UNSEEN}
            unseen_b = {k: v for k, v in (b or {}).items() if k in KERNEL_ENV_UNSEEN}
            if unseen_a != unseen_b:
                out.append(key)
        elif a != b:
            out.append(key)
    return out


def warn_if_kernels_moved(
    recorded: dict[str, Any], what: str, logger: logging.Logger
) -> list[str]:
    """Log a warning where a run recorded on other kernels is resumed here; returns
    :func:`kernel_mismatch`."""
    moved = kernel_mismatch(recorded)
    if moved:
        logger.warning(
            "resuming %s on other numerical kernels than it started on (%s differ): "
            "the rest of the run can differ from an uninterrupted run on either "
            "machine (docs/reproduction.md, 'What moves a run')",
            what,
            ", ".join(moved),
        )
    return moved


def _blas_parts(entry: str) -> tuple[str, str]:
    """``"openblas 0.3.30 (Haswell)"`` -> ``("openblas 0.3.30", "Haswell")``."""
    lib, _, arch = entry.partition(" (")
    return lib, arch.rstrip(")")


@functools.cache
def git_revision() -> str:
    """``git rev-parse HEAD`` of the codesign source tree, or ``"unknown"``."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


@functools.cache
def git_dirty() -> bool | None:
    """Whether the codesign package's files differ from :func:`git_revision` (a
    modified, staged, deleted or untracked file under the package), or ``None`` where
    git cannot tell (no git, not a checkout). Results record it beside the revision,
    so that a result made with edited code is not attributed to a clean commit."""
    package = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "status", "--porcelain", "--", str(package)],
            cwd=package,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return bool(out.stdout.strip())


def atomic_write(
    path: str | os.PathLike[str], write: Callable[[IO[bytes]], None]
) -> Path:
    """Write a file atomically: ``write(fh)`` into a temporary file in the same
    folder, fsync, then rename over ``path``. A crash mid-write leaves the previous
    file intact. The file gets the usual permissions (``0o666`` minus the umask).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_json(
    path: str | os.PathLike[str], data: Any, *, indent: int = 1, allow_nan: bool = True
) -> Path:
    """:func:`atomic_write` of ``data`` as JSON (with a final newline)."""
    text = json.dumps(data, indent=indent, allow_nan=allow_nan) + "\n"

    def write(fh: IO[bytes]) -> None:
        fh.write(text.encode())

    return atomic_write(path, write)
