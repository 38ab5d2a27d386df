"""docs/usage.md's node example, run as the shell script it is: the monitor warns of the breaches it documents."""

import os
import re
import subprocess

from conftest import BIN, ROOT


def _node_example() -> str:
    """docs/usage.md's three-node example, as lines of shell."""
    text = (ROOT / "docs" / "usage.md").read_text(encoding="utf-8").splitlines()
    start = next(k for k, x in enumerate(text) if x.startswith("    export ROS_AUTOMATIC_DISCOVERY_RANGE"))
    block = []
    for x in text[start:]:
        if not x.startswith("    "):
            break
        block.append(x[4:])
    return "\n".join(block)


def test_the_node_example_warns_of_the_breaches_it_documents(tmp_path):
    from para_sim_ros.recording import cdr
    from para_sim_ros.recording.reader import read

    script = _node_example()
    assert "wait_for_subscribers:=2" in script and script.index("monitor &") < script.index("simulator ")
    # this session's own DDS domain, the installed scripts, the shipped config
    script = re.sub(r"ROS_DOMAIN_ID=\d+", f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}", script)
    script = script.replace(".venv/bin/", f"{BIN}/").replace("config/", f"{ROOT / 'config'}/")
    r = subprocess.run(["bash", "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert (tmp_path / "run1" / "metadata.yaml").is_file()
    levels: dict[str, list[int]] = {}
    for m in read(tmp_path / "run1", fast={"diagnostic_msgs/msg/DiagnosticArray": cdr.diagnostic_array},
                  decode=lambda topic: topic == "/airdrop/interaction_warnings"):
        if m.topic == "/airdrop/interaction_warnings":
            for level, name, _ in m.message[1]:
                levels.setdefault(name.rsplit("/", 1)[0], []).append(level)
    # the paper's criterion judged every adjacent pair (4 of 5 below Eq. 6), and the doors' breaches warned
    assert sorted(levels["airdrop/critical"]) == [0, 2, 2, 2, 2]
    assert cdr.WARN in levels["airdrop/pair"]
    assert "missed=0" in r.stderr + r.stdout
