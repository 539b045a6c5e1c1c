"""docs/extending.md runs as written: its env module, its script and its shell command.

The guide's code blocks are extracted and run in a fresh folder, in a subprocess, with
its sizes (frames, budgets) cut down; each cut is asserted to have matched, so the guide
cannot drift from what this test runs. Run at full size with
``python tests/test_extending.py OUT_DIR`` (about 3 min on the 2-core VM).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "extending.md"

#: The guide's sizes and what the test runs instead.
SMALL = {
    "FRAMES = 1_000_000": "FRAMES = 4_096",
    "BUDGET = 15": "BUDGET = 3",
    "budget=20": "budget=4",
    "--budget 15": "--budget 2",
}


def guide_blocks() -> tuple[str, str, list[str]]:
    """The env module, the Python blocks after it joined into one script, and the
    shell commands (their line continuations joined)."""
    text = GUIDE.read_text()
    python = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    shell = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    assert python and python[0].startswith("# reach_env.py\n"), "module block first"
    assert len(shell) == 3, "the check, envs and optimize commands"
    commands = [c.replace("\\\n", " ").strip() for c in shell]
    return python[0], "\n".join(python[1:]), commands


def write_guide(folder: Path, sizes: dict[str, str]) -> tuple[Path, list[str]]:
    module, script, commands = guide_blocks()
    for old, new in sizes.items():
        texts = [script, *commands]
        assert sum(t.count(old) for t in texts) == 1, old
        script, *commands = [t.replace(old, new) for t in texts]
    (folder / "reach_env.py").write_text(module)
    (folder / "guide.py").write_text(script)
    python = [c.replace("python ", f"{sys.executable} ", 1) for c in commands]
    return folder / "guide.py", python


def run_guide(folder: Path, sizes: dict[str, str]) -> tuple[str, list[Any]]:
    """Run the script, then each shell command: the script's stdout and each
    command's output (parsed if it is JSON)."""
    script, commands = write_guide(folder, sizes)
    out = subprocess.run(
        [sys.executable, script.name],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=1500,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    reports = []
    for command in commands:
        cli = subprocess.run(
            command,
            shell=True,
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert cli.returncode == 0, cli.stderr[-3000:]
        text = cli.stdout
        reports.append(json.loads(text) if text[:1] in "{[" else text)
    return out.stdout, reports


def test_the_extending_guide_runs_as_written(tmp_path: Path) -> None:
    stdout, (check, listing, summary) = run_guide(tmp_path, SMALL)
    lines = [line for line in stdout.splitlines() if "[torchrl]" not in line]
    # The size-independent output is the one the guide shows.
    text = GUIDE.read_text()
    assert lines[0] in text and lines[0].startswith("['class', 'gymnasium'")
    frames, _, _ = lines[1].split()
    assert int(frames) >= 4096
    assert sum(line.startswith("gain ") for line in lines) == 8
    assert (tmp_path / "runs/reach/policy.pt").is_file()
    # The CLI checked the user's env, and ran GA over it with the user's policy.
    assert check["passed"] and set(check["checks"].values()) == {"ok"}
    # The listing shows the user's env as the guide does, after codesign's four.
    shown = text.split("python -m codesign envs --import reach_env\n```")[1]
    shown = shown.split("```text\n...\n")[1].split("```")[0]
    assert listing.endswith(shown) and listing.startswith("codesign/Catch-v0  (")
    assert summary["env_id"] == "reach_env:toy/Reach-v0"
    assert summary["method"] == "ga" and summary["iterations"] == 2
    assert 0.2 <= summary["best_design"]["gain"] <= 3.0
    assert (tmp_path / "runs/reach-opt/ga-seed0.json").is_file()


if __name__ == "__main__":
    folder = Path(sys.argv[1])
    folder.mkdir(parents=True, exist_ok=True)
    stdout, reports = run_guide(folder, {})
    print(stdout)
    for report in reports:
        print(report if isinstance(report, str) else json.dumps(report, indent=2))
