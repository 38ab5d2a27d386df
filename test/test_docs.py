"""The commands the README and docs/ give are run as written, so an example cannot drift from the code.

Every `para-sim` line of their code blocks that finishes in seconds is run by the installed
console script, its outputs moved into a temporary folder; the ones that take minutes (a live
drop, a Monte Carlo, a recording's analysis, a probability plan) are listed in SLOW with the
reason (their command lines are still parsed); test_docs_nodes.py runs the node example of
docs/usage.md as the shell script it is.
"""

import os
import re
import shlex
import subprocess
from pathlib import Path

import pytest
from conftest import BIN, ROOT

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: Subcommands not run here, and why (each is run end to end by its own tests).
SLOW = {"live": "a whole drop on DDS (test_live, test_safety_answer)",
        "montecarlo": "thousands of drops (test_montecarlo)",
        "analyze": "needs a recording (test_live, test_safety_answer)"}
#: Flags whose value is a path the command writes.
OUTPUTS = ("--out", "--plot", "--geojson", "--kml", "--csv")


def documented_commands() -> list[tuple[str, int, str]]:
    """(file, line, command) of every `.venv/bin/para-sim` line in an indented code block."""
    found = []
    for doc in DOCS:
        for k, line in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
            m = re.match(r"^    \.venv/bin/para-sim (.*)$", line)
            if m:
                found.append((doc.name, k, m.group(1).split("#", 1)[0].strip()))
    return found


def _words(command: str) -> list[str]:
    """The argument list of a documented command, its optional "[--flag ...]" parts left out."""
    return shlex.split(re.sub(r"\s+\[--?[^\]]*\]", "", command))  # "[--json]", not "='[90, 145]'"


def _slow(words: list[str]) -> bool:
    """Whether a command takes minutes (SLOW, or a plan priced by a Monte Carlo)."""
    return words[0] in SLOW or "--probability" in words


def test_the_docs_have_commands_and_every_one_names_a_real_subcommand():
    cmds = documented_commands()
    assert len(cmds) >= 15
    known = {"jump", "carp", "reproduce", "plan", "analyze", "live", "montecarlo"}
    assert {shlex.split(c)[0] for _, _, c in cmds} <= known


@pytest.mark.parametrize(("doc", "line", "command"), documented_commands(),
                         ids=[f"{d}:{k}" for d, k, _ in documented_commands()])
def test_a_documented_command_runs_as_written(doc, line, command, tmp_path):
    from para_sim_ros.cli.main import build_parser

    words = _words(command)
    build_parser().parse_args(words)  # every one, the slow ones too, is a command line the CLI takes
    if _slow(words):
        return  # run end to end by its own module (SLOW says which)
    for k, w in enumerate(words[:-1]):
        if w in OUTPUTS:
            words[k + 1] = str(tmp_path / Path(words[k + 1]).name)
    r = subprocess.run([str(BIN / "para-sim"), *words], cwd=ROOT, capture_output=True, text=True, timeout=600,
                       env=os.environ.copy())
    assert r.returncode == 0, f"{doc}:{line}: {command}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    assert "Traceback" not in r.stderr
