"""One safety answer: `jump`, `analyze` and the live monitor judge a stick the same, by criteria named alike.

Real nodes over real DDS (`para-sim live`), the recording analysed by `para-sim analyze`, the
same stick flown by `para-sim jump`: the critical distance of each adjacent pair to 0.01 m, its
clearance to 0.1 m, the verdict as the same object; summary.md and analysis.md open with it.
"""

from conftest import ROOT
from safety import agree, three_ways

DEMO = ROOT / "config" / "two_queue_stick.yaml"


def test_the_demo_stick_gets_one_answer_from_jump_analyze_and_the_live_monitor(tmp_path):
    jump, analysis, monitor, summary, page = three_ways(DEMO, tmp_path / "out")
    agree(jump, analysis, monitor)
    v = jump["verdict"]
    assert v["criterion"] == "critical_distance" and v["safe"] is False and v["failing"] == 4
    assert ["j03", "j04"] not in v["failing_pairs"]  # 15.19 m at line stretch: safe by the paper
    first = next(line for line in summary.splitlines()[1:] if line.strip())
    assert first.startswith("**UNSAFE by critical_distance") and "4 of 5 adjacent pairs fail" in first
    assert page.splitlines()[2].startswith("**UNSAFE by critical_distance")
    # the parts as the simulator had them: never the deploying segment drawn at full length
    assert analysis["parts"] == "recorded"
    assert min(p["clearance"] for p in analysis["pairs"]) > 2.5
