"""The README's Quick-start commands and .ci/run hold to each other.

.ci/run reads the README's test command and runs it verbatim; these tests check what it reads is the README's
second Quick-start command, that both commands install into a virtual environment (a Debian 12 system Python
refuses ``pip install`` outside one, PEP 668, and has no ``python`` command before one is activated), and that
.ci/run installs every Debian package the README names and lints the tree.
"""

from __future__ import annotations

import re
import subprocess

from helpers import ROOT

VENV = "python3 -m venv .venv && . .venv/bin/activate && "


def _quick_start() -> tuple[str, list[str]]:
    """The Quick-start section's text and the commands of its shell block (comments and blank lines aside)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Quick start\n", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```sh\n(.*?)```", section, re.S)
    assert block, "README.md's Quick start has no ```sh block"
    cmds = [ln for ln in block.group(1).splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    return section, cmds


def test_ci_runs_the_readmes_test_command_verbatim():
    _, cmds = _quick_start()
    assert len(cmds) == 2
    out = subprocess.run(["bash", str(ROOT / ".ci" / "run"), "--print-command"], capture_output=True, text=True,
                         check=True, timeout=60)
    assert out.stdout == cmds[1] + "\n"
    assert cmds[1].endswith("python -m pytest -q -n auto")


def test_quick_start_commands_install_into_a_virtual_environment():
    section, cmds = _quick_start()
    for cmd in cmds:
        assert cmd.startswith(VENV), cmd
        assert "--break-system-packages" not in cmd and "sudo" not in cmd
    assert cmds[0].endswith("pip install -e . && path-detail demo -o out/")
    assert "python3-venv" in section
    assert ".venv/" in (ROOT / ".gitignore").read_text(encoding="utf-8").split()


def test_ci_installs_the_debian_packages_the_readme_names_and_runs_ruff():
    section, _ = _quick_start()
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    named = {pkg for found in re.findall(r"apt-get install ([a-z0-9 .-]+)`", section) for pkg in found.split()}
    loop = re.search(r"for pkg in ([a-z0-9 .-]+); do", script)
    assert loop and set(loop.group(1).split()) == named == {"libgl1", "libegl1", "libegl-mesa0", "libgl1-mesa-dri",
                                                           "python3-venv", "chromium"}
    lines = [ln.strip() for ln in script.splitlines()]
    assert lines.index("ruff check .") > lines.index('eval "$cmd"')
