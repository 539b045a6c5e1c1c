"""Write docs/api.md, the API reference, from the public names and their docstrings.

Every name in the ``__all__`` of codesign's public packages gets its signature, the
file it is defined in and its docstring's first paragraph; a class also lists its
public methods and properties. The test suite regenerates the page and compares it to
the committed one (tests/test_package.py), so it cannot fall behind the code.

Run ``python scripts/api_reference.py`` (``--check`` exits 1 if the page is stale).
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import inspect
import re
import sys
import types
import typing
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "api.md"

#: The public packages, in the order a reader meets them.
MODULES = (
    ("codesign", "The package: the spaces and the one-call design optimisation."),
    ("codesign.envs", "The environments' registration, lookup and contract checker."),
    ("codesign.envs.base", "The base class of every environment."),
    ("codesign.robustness", "The caging-based robustness scores."),
    ("codesign.policy", "The universal policy: training, checkpoints and scoring."),
    ("codesign.bo", "Design optimisation: MTBO, BO (Ax), GA and random search."),
    ("codesign.experiments", "The paper's evaluation: runner, analyses and figures."),
    ("codesign.experiments.analysis", "The statistics behind Table I and the claims."),
    ("codesign.experiments.figures", "The paper's figures drawn from a results tree."),
    ("codesign.experiments.paper", "The paper's own numbers, for comparison."),
)


def _summary(obj: object) -> str:
    """The docstring's first paragraph, on one line (empty if there is none)."""
    doc = inspect.getdoc(obj) or ""
    first = doc.strip().split("\n\n")[0]
    text = " ".join(line.strip() for line in first.splitlines())
    return _markdown(text)


def _markdown(text: str) -> str:
    """reST's inline markup as Markdown: ``x`` and :role:`~a.b.x` become `x`."""
    text = re.sub(
        r":\w+:`~?([^`]+)`",
        lambda m: (
            f"`{m.group(1).rsplit('.', 1)[-1]}`"
            if m.group(0).split("`")[1].startswith("~")
            else f"`{m.group(1)}`"
        ),
        text,
    )
    return text.replace("``", "`")


class _Raw:
    """An annotation printed as written (``from __future__ import annotations``
    leaves them as strings, which ``inspect`` would quote)."""

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return self.text


def _raw(annotation: object) -> object:
    if isinstance(annotation, str):
        return _Raw(annotation)
    if isinstance(annotation, typing.ForwardRef):
        return _Raw(annotation.__forward_arg__)
    return annotation


def _signature(name: str, obj: object, *, wrap: bool = True) -> str:
    try:
        sig = inspect.signature(obj)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return name
    params = [p.replace(annotation=_raw(p.annotation)) for p in sig.parameters.values()]
    sig = sig.replace(parameters=params, return_annotation=_raw(sig.return_annotation))
    one_line = f"{name}{sig}"
    if len(one_line) <= 88 or not wrap:
        return one_line
    # One parameter a line, as black would lay it out.
    parts: list[str] = []
    star = False
    for i, p in enumerate(params):
        if p.kind is p.VAR_POSITIONAL:
            star = True
        elif p.kind is p.KEYWORD_ONLY and not star:
            parts.append("*")
            star = True
        parts.append(str(p))
        following = params[i + 1].kind if i + 1 < len(params) else None
        if p.kind is p.POSITIONAL_ONLY and following is not p.POSITIONAL_ONLY:
            parts.append("/")
    ret = sig.return_annotation
    arrow = "" if ret is inspect.Signature.empty else f" -> {ret!r}"
    body = "".join(f"    {part},\n" for part in parts)
    return f"{name}(\n{body}){arrow}"


def _doc_comments(module: types.ModuleType) -> dict[str, str]:
    """``#:`` comments above module-level assignments, by name (Sphinx's form)."""
    try:
        source = inspect.getsource(module).splitlines()
    except (OSError, TypeError):
        return {}
    found: dict[str, str] = {}
    comment: list[str] = []
    for line in source:
        if line.startswith("#:"):
            comment.append(line[2:].strip())
            continue
        match = re.match(r"([A-Za-z_]\w*)\s*[:=]", line)
        if match and comment:
            found[match.group(1)] = " ".join(comment)
        comment = []
    return found


def _where(obj: object) -> str:
    try:
        path = Path(inspect.getfile(obj))  # type: ignore[arg-type]
    except TypeError:
        return ""
    try:
        rel = path.relative_to(ROOT).as_posix()
    except ValueError:
        return ""
    return f" ([`{rel}`](../{rel}))"


def _members(cls: type) -> list[str]:
    """Lines for the public methods and properties a class defines or inherits from
    codesign (not from object, gymnasium or the standard library)."""
    lines = []
    seen: set[str] = set()
    for klass in cls.__mro__:
        if not klass.__module__.startswith("codesign"):
            continue
        for attr, value in vars(klass).items():
            if attr.startswith("_") or attr in seen:
                continue
            seen.add(attr)
            if isinstance(value, property):
                lines.append(f"- `{attr}` (property): {_summary(value)}".rstrip(": "))
            elif isinstance(value, classmethod | staticmethod):
                bound = getattr(cls, attr)
                sig = _signature(attr, bound, wrap=False)
                lines.append(f"- `{sig}`: {_summary(bound)}")
            elif inspect.isfunction(value):
                sig = _signature(attr, value, wrap=False).replace("(self, ", "(")
                sig = sig.replace("(self)", "()")
                lines.append(f"- `{sig}`: {_summary(value)}".rstrip(": "))
    return sorted(lines, key=str.lower)


def _entry(name: str, obj: object, comment: str) -> list[str]:
    if isinstance(obj, types.ModuleType):
        return [f"### `{name}` (module)", "", _summary(obj), ""]
    if inspect.isclass(obj):
        if getattr(obj, "_is_protocol", False):  # implemented, not instantiated
            out = [f"### `{name}` (protocol){_where(obj)}", "", _summary(obj), ""]
            return [*out, *_members(obj), ""]
        kind = "exception" if issubclass(obj, BaseException) else "class"
        out = [
            f"### `{name}` ({kind}){_where(obj)}",
            "",
            f"```python\n{_signature(name, obj).removesuffix(' -> None')}\n```",
            "",
            _summary(obj),
            "",
        ]
        members = _members(obj)
        return out + ([*members, ""] if members else [])
    if comment and not inspect.isfunction(obj):  # an alias or a constant
        return [
            f"### `{name}`",
            "",
            f"```python\n{name} = {_short(obj)}\n```",
            "",
            comment,
            "",
        ]
    if callable(obj):
        return [
            f"### `{name}`{_where(obj)}",
            "",
            f"```python\n{_signature(name, obj)}\n```",
            "",
            _summary(obj),
            "",
        ]
    return [f"### `{name}`", "", f"```python\n{name} = {_short(obj)}\n```", ""]


def _short(obj: object) -> str:
    """``repr(obj)``; for a long one, a dict's keys or a sequence's length."""

    def clean(text: str) -> str:
        text = text.replace("typing.", "").replace("collections.abc.", "")
        return re.sub(r"codesign(\.\w+)+\.", "", text)

    text = clean(repr(obj))
    if len(text) <= 88:
        return text
    if isinstance(obj, dict):
        keys = "{" + ", ".join(f"{k!r}: ..." for k in obj) + "}"
        return keys if len(keys) <= 88 else f"{{...}}  # {len(obj)} entries"
    if isinstance(obj, tuple | list):
        return f"{type(obj).__name__}(...)  # {len(obj)} entries"
    return text


def _comment(name: str, obj: object) -> str:
    """The ``#:`` comment of ``name`` in whichever codesign module assigns it."""
    for module_name, module in sorted(sys.modules.items()):
        if module_name.startswith("codesign") and getattr(module, name, None) is obj:
            text = _doc_comments(module).get(name)
            if text:
                return text
    return ""


def render() -> str:
    lines = [
        "# API reference",
        "",
        "Every public name of codesign, by package, with its signature, its file",
        "and the first paragraph of its docstring (`help(name)` in Python has the",
        "rest). Generated by `python scripts/api_reference.py`; the test suite checks",
        "that it is current.",
        "",
    ]
    for module, blurb in MODULES:
        lines.append(f"- [`{module}`](#{module.replace('.', '')}): {blurb}")
    lines.append("")
    documented: dict[int, str] = {}  # where each object (not a scalar) is listed
    for module, blurb in MODULES:
        mod = importlib.import_module(module)
        names = getattr(mod, "__all__", None) or [
            n
            for n, v in vars(mod).items()
            if inspect.isclass(v) and v.__module__ == module
        ]
        lines += [f"## `{module}`", "", blurb, ""]
        again: dict[str, list[str]] = {}
        for name in sorted(names, key=str.lower):
            obj = getattr(mod, name)
            if name.startswith("__"):
                continue
            if id(obj) in documented:
                again.setdefault(documented[id(obj)], []).append(f"`{name}`")
                continue
            if not isinstance(obj, int | float | str | bytes | type(None)):
                documented[id(obj)] = f"`{module}`"
            lines += _entry(name, obj, _markdown(_comment(name, obj)))
        for where, listed in again.items():
            lines += [f"Also here, listed under {where}: {', '.join(listed)}.", ""]
    return "\n".join(lines).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if stale")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        old = PAGE.read_text() if PAGE.exists() else ""
        if old != text:
            diff = difflib.unified_diff(
                old.splitlines(),
                text.splitlines(),
                "docs/api.md",
                "generated",
                lineterm="",
            )
            print("\n".join(list(diff)[:40]), file=sys.stderr)
            print(
                f"{PAGE} is stale: run python scripts/api_reference.py", file=sys.stderr
            )
            return 1
        return 0
    PAGE.write_text(text)
    print(f"wrote {PAGE} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
