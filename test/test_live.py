"""`para-sim live` end to end on a real DDS graph, then `para-sim analyze` of its recording."""

import json
import math

import numpy as np
import pytest
from conftest import run_cli, write_params
from mcap.reader import make_reader
from test_recording import typestore_from

from para_sim_ros.analysis import playback
from para_sim_ros.cli import jump_result
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.recording.reader import read, topics

STICK = {"aircraft.speed": 60.0, "aircraft.altitude": 80.0, "stick.masses": [90.0, 120.0, 70.0, 145.0],
         "stick.queues": 2, "stick.interval": 0.4, "publish_rate_hz": 50.0, "real_time_factor": 4.0}


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("live")
    cfg = write_params(tmp / "unsafe_stick.yaml", **STICK)
    out = tmp / "out"
    r = run_cli("live", "--config", str(cfg), "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    return cfg, out, out / "unsafe_stick" / "unsafe_stick_0.mcap", r


def _reported_counts(out, name, key):
    """The counts a node wrote in its status file at exit (what `live` reads), checked against its log line."""
    status = json.loads((out / "logs" / f"{name}.json").read_text())
    assert status["node"] == name and status["state"] == "finished", status
    assert status["since"]["finished"] >= min(status["since"].values())
    verb = "published" if key == "published" else "recorded"
    line = next(x for x in (out / "logs" / f"{name}.log").read_text().splitlines() if f"]: {verb} " in x)
    assert {k: int(v) for k, v in (i.rsplit("=", 1) for i in line.split(f"]: {verb} ", 1)[1].split())} == status[key]
    return status[key]


def test_every_published_message_is_in_the_file(live):
    _, out, mcap, r = live
    published = _reported_counts(out, "simulator", "published")
    for topic, n in _reported_counts(out, "monitor", "published").items():
        published[topic] = published.get(topic, 0) + n  # both publish on /diagnostics
    assert _reported_counts(out, "recorder", "recorded") == {t: v["count"] for t, v in topics(mcap).items()}
    recorded = {t: v["count"] for t, v in topics(mcap).items()}
    assert published == recorded
    assert published["/airdrop/j01/pose"] > 100 and published["/airdrop/interaction_warnings"] > 0
    assert "every published message recorded" in r.stdout
    assert "WARN" in r.stdout and (out / "summary.md").read_text().count("| j0") >= 1


def test_channels_carry_qos_and_schemas_parse(live):
    _, _, mcap, _ = live
    with mcap.open("rb") as f:
        summary = make_reader(f).get_summary()
    by_topic = {c.topic: c for c in summary.channels.values()}
    assert "durability: transient_local" in by_topic["/airdrop/j01/phase"].metadata["offered_qos_profiles"]
    # reliable, so the recording keeps every tick's clock; a use_sim_time node's best-effort reader matches it
    assert "reliability: reliable" in by_topic["/clock"].metadata["offered_qos_profiles"]
    for c in summary.channels.values():  # rosbag2's type hash, as every publisher reports it
        assert c.metadata["topic_type_hash"].startswith("RIHS01_") and len(c.metadata["topic_type_hash"]) == 71
    for sc in summary.schemas.values():
        typestore_from(sc.name, sc.data.decode())


def test_file_decodes_completely_with_two_independent_readers(live):
    _, _, mcap, _ = live
    with mcap.open("rb") as f:
        summary = make_reader(f).get_summary()
    stores = {sc.name: typestore_from(sc.name, sc.data.decode()) for sc in summary.schemas.values()}
    n = 0
    for m in read(mcap):
        other = stores[m.type_name].deserialize_cdr(m.data, m.type_name)
        if m.type_name == "geometry_msgs/msg/PoseStamped":
            assert other.pose.position.x == m.message.pose.position.x
        # rosbag2's times: publish = the send time, log = the receive time (wall ns), not the sim stamp
        assert 0 <= m.log_time - m.publish_time < 60 * 10**9
        n += 1
    assert n == summary.statistics.message_count


#: The type hash of Jazzy's tf2_msgs/msg/TFMessage (REFERENCES.md; what a ROS install's tf2 reports).
JAZZY_TF_MESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"


def test_the_recording_is_a_rosbag2_bag_that_rosbags_reads(live):
    _, out, mcap, _ = live
    bag = out / "unsafe_stick"
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "unsafe_stick_0.mcap"]
    assert (out / "summary.md").is_file() and (out / "logs").is_dir()  # beside the bag, not in it
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    counts = {t: v["count"] for t, v in topics(mcap).items()}
    with Reader(bag) as reader:
        assert reader.message_count == sum(counts.values())
        seen = {}
        for conn, _stamp, raw in reader.messages():
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
            if conn.topic == "/airdrop/poses":
                assert len(store.deserialize_cdr(raw, conn.msgtype).poses) == 4
        assert seen == counts
        assert {c.topic: c.digest for c in reader.connections}["/airdrop/poses"].startswith("RIHS01_")
        # TF (issue 21): the vendored tf2_msgs is Jazzy's own type, hash and all; rosbags' Jazzy store reads it
        tf_conns = {c.topic: c for c in reader.connections if c.topic in ("/tf", "/tf_static")}
        assert sorted(tf_conns) == ["/tf", "/tf_static"]
        for c in tf_conns.values():
            assert c.msgtype == "tf2_msgs/msg/TFMessage" and c.digest == JAZZY_TF_MESSAGE_HASH
        frames = [[t.child_frame_id for t in store.deserialize_cdr(raw, c.msgtype).transforms]
                  for c, _, raw in reader.messages(connections=list(tf_conns.values()))]
        assert ["drop_zone", "release_point"] in frames and ["aircraft", "j01", "j02", "j03", "j04"] in frames
    with mcap.open("rb") as f:
        records = list(make_reader(f).iter_metadata())
    assert [r.name for r in records] == ["rosbag2"] and "topics_with_message_count" in records[0].metadata[
        "serialized_metadata"]


def test_analyze_finds_the_monitors_pairs_and_jumps_critical_distances(live, tmp_path):
    cfg, out, mcap, _ = live
    r = run_cli("analyze", str(out / "unsafe_stick"), "--out", str(tmp_path / "an"), "--json")
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    assert result["breaching_pairs_offline"] == result["breaching_pairs_monitor"] != []
    assert all(w["agree"] for w in result["warnings"])
    offline, _ = jump_result(Scenario.load(cfg))
    for a, b in zip(result["pairs"], offline["pairs"], strict=True):
        assert (a["leader"], a["follower"]) == (b["leader"], b["follower"])
        assert a["critical_distance"] == pytest.approx(b["critical_distance"], abs=0.01)
        assert a["critical_time"] == pytest.approx(b["critical_time"], abs=1e-9)
        # nearest parts from the recording (the deploying segment drawn whole: never above offline's
        # by more than the ticks' sampling of a fast-closing pair)
        assert 0.0 <= a["clearance"] <= a["min_distance"] + 1e-9
        assert a["clearance"] <= b["clearance"] + 1.0
    for name in ("side_view.png", "separation.png", "plan_view.png"):
        assert (tmp_path / "an" / name).read_bytes()[:4] == b"\x89PNG"
    rows = (tmp_path / "an" / "trajectories.csv").read_text().splitlines()
    assert rows[0].startswith("id,t_s,x_m") and len(rows) == 1 + 4 * result["ticks"]
    pb = playback.load(mcap)
    assert [pb.phases[j] for j in ("j01", "j04")] == [["aboard", "deploying", "inflating", "descending", "landed"]] * 2
    assert np.all(np.diff(pb.ticks) > 0)


def test_analyze_bad_input_exits_2_with_one_line(live, tmp_path):
    _, _, mcap, _ = live
    cut = tmp_path / "cut.mcap"
    data = mcap.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    (tmp_path / "empty.mcap").write_bytes(b"")
    (tmp_path / "text.mcap").write_text("no")
    from para_sim_ros.recording.writer import McapWriter

    with McapWriter(tmp_path / "other.mcap") as w:
        w.add_channel("/chatter", "std_msgs/msg/String")
    cases = [tmp_path / "missing.mcap", tmp_path / "empty.mcap", tmp_path / "text.mcap", cut, tmp_path / "other.mcap"]
    for path in cases:
        r = run_cli("analyze", str(path), "--out", str(tmp_path / "x"))
        assert r.returncode == 2, (path, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr, r.stderr
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = run_cli("analyze", str(mcap), "--out", str(blocker / "sub"))
    assert r.returncode == 2 and "--out" in r.stderr
    assert not (tmp_path / "x").exists() or not any((tmp_path / "x").iterdir())


def test_live_bad_config_exits_2_before_anything_runs(tmp_path):
    cfg = write_params(tmp_path / "bad.yaml", **{**STICK, "stick.masses": [-90.0]})
    r = run_cli("live", "--config", str(cfg), "--out", str(tmp_path / "out"))
    assert r.returncode == 2 and "stick.masses[0]" in r.stderr
    assert not (tmp_path / "out").exists()


def test_a_hostile_corpus_never_tracebacks_and_never_loses_data_silently(live, tmp_path):
    # Truncations, bit flips, foreign types and schemas, missing fields and topics, NaN, an alias
    # bomb and a decompression bomb, all made from the real recording: each is exit 2 with one
    # line naming what is wrong, in bounded time and memory (3 GiB address space), or, for a
    # flip outside the chunks' checksummed records (indexes, summary, a chunk's start and end
    # times), exit 0 with every message still there; a flip inside them is caught by the chunk's
    # CRC (exit 2), unless it changes nothing the CRC covers: a bit of a zstd stream that
    # decompresses to the same records (seen: 1 of 60, fresh-clone CI of session 15) must then
    # leave the analysis whole, as a flip outside them.
    import hostile

    _, _, mcap, _ = live
    files = hostile.corpus(mcap, tmp_path)
    results = hostile.analyse_all([p for p, _ in files.values()], tmp_path)
    base = json.loads(run_cli("analyze", str(mcap), "--out", str(tmp_path / "base"), "--json").stdout)
    assert sorted(p.name for p in (tmp_path / "base").glob("*.png"))  # the figures, drawn once
    for name, (path, expect) in files.items():
        r = results[str(path)]
        lines = r["stderr"].strip().splitlines()
        assert r["seconds"] < 60 and r["peak_mb"] < 2500, (name, r)
        assert isinstance(r["code"], int), (name, r)
        if expect in ("flip", "flip-chunk") and r["code"] in (0, 3):
            got = json.loads((tmp_path / f"{path.name}.out" / "analysis.json").read_text())
            assert got["topics"] == base["topics"] and got["pairs"] == base["pairs"], name
            assert not list((tmp_path / f"{path.name}.out").glob("*.png"))  # --no-figures
            continue
        assert r["code"] == 2, (name, r)
        assert len(lines) == 1 and "Traceback" not in r["stderr"] and len(lines[0]) < 700, (name, r["stderr"][:800])
        if expect not in ("flip", "flip-chunk"):
            assert expect in lines[0], (name, lines[0])
    inside = [n for n, (_, e) in files.items() if e == "flip-chunk"]
    assert len(inside) >= 20  # most of the file is chunks: the corpus does test the CRCs
    caught = [n for n in inside if results[str(files[n][0])]["code"] == 2]
    assert len(caught) >= 0.9 * len(inside), (len(caught), len(inside))  # a harmless flip is the rare one


def test_recover_says_how_much_it_dropped(live, tmp_path):
    _, _, mcap, _ = live
    data = mcap.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 3 // 4])
    r = run_cli("analyze", str(cut), "--recover", "--out", str(tmp_path / "o"), "--json")
    assert r.returncode in (0, 3), r.stderr
    result = json.loads(r.stdout)
    rec = result["recovery"]
    assert rec["stopped_at"] is not None and rec["stopped_at"] <= len(data) * 3 // 4 and rec["messages"] > 0
    assert "stopped at byte" in r.stderr and "bytes dropped" in r.stderr
    # the analysis says it is partial, first (issue 33 item 12): its JSON, its page, the whole-file one not
    assert "recovered from a damaged recording" in result["partial"]
    assert result == json.loads((tmp_path / "o" / "analysis.json").read_text())
    page = (tmp_path / "o" / "analysis.md").read_text().splitlines()
    assert page[0].endswith("(PARTIAL)") and page[2].startswith("**PARTIAL: recovered from a damaged recording")
    whole = run_cli("analyze", str(mcap), "--out", str(tmp_path / "whole"), "--json")
    assert json.loads(whole.stdout)["partial"] is None
    # wherever the file is cut, its last ticks' deployment (published after their poses) may be lost:
    # the recovered analysis ends at the last whole tick, never refuses the file for it
    for k in range(1, 10):
        cut.write_bytes(data[: len(data) * k // 10])
        r = run_cli("analyze", str(cut), "--recover", "--out", str(tmp_path / f"o{k}"), "--json", "--no-figures")
        assert r.returncode in (0, 3), (k, r.stderr[-500:])


def test_summary_keeps_the_worst_pairs_on_the_page_and_every_pair_in_the_table(tmp_path):
    from para_sim_ros.ros.live_summary import PAGE_PAIRS, PAIRS_TABLE, LiveResult, PairLog, pairs_csv, summary_markdown

    pairs = {(f"j{k:04d}", f"j{k + 1:04d}"): PairLog(first=0.1 * k, last=0.1 * k + 1.0, closest=20.0 - 0.01 * k,
                                                     threshold=13.85, warnings=3) for k in range(500)}
    result = LiveResult(recording=tmp_path / "bag", summary=tmp_path / "summary.md", pairs=pairs,
                        coverage={"evaluated": 10, "missed": 0, "late": 0, "spans": []},
                        offline={"agree": True, "pairs_monitor": list(pairs), "pairs_offline": list(pairs)})
    page = summary_markdown(result, tmp_path / "stick.yaml")
    rows = [line for line in page.splitlines() if line.startswith("| j")]
    assert len(rows) == PAGE_PAIRS and rows[0].startswith("| j0499-j0500 |")  # the closest first
    assert f"500 pairs came within their Eq. 6 distance; the {PAGE_PAIRS} closest" in page and PAIRS_TABLE in page
    table = pairs_csv(result).splitlines()
    assert len(table) == 501 and table[1].startswith("j0499,j0500,") and table[-1].startswith("j0000,j0001,")
    assert "tf2_msgs is not installed" not in page  # `make` built it into this venv


def test_a_pip_only_install_without_tf2_msgs_says_so_in_the_summary(tmp_path, monkeypatch, capsys):
    from para_sim_ros.ros import live_summary as ls

    monkeypatch.setattr(ls, "TF_AVAILABLE", False)
    result = ls.LiveResult(recording=tmp_path / "bag", summary=tmp_path / "summary.md", pairs={},
                           coverage={"evaluated": 10, "missed": 0, "late": 0, "spans": []}, offline={})
    page = ls.summary_markdown(result, tmp_path / "stick.yaml")
    assert page.count("tf2_msgs is not installed") == 1 and "make venv .venv/.tf2_msgs" in page
    ls.print_summary(result)
    assert capsys.readouterr().out.count("tf2_msgs is not installed") == 1


def test_a_run_whose_simulator_reported_no_counts_is_never_reported_checked(tmp_path, capsys):
    from para_sim_ros.ros.live_summary import LiveResult, print_summary, summary_markdown

    checked = dict(recording=tmp_path / "bag", summary=tmp_path / "summary.md",
                   offline={"agree": True, "pairs_monitor": [], "pairs_offline": []},
                   coverage={"evaluated": 10, "missed": 0, "late": 0, "spans": []})
    assert LiveResult(**checked).safe_to_report
    result = LiveResult(**checked, simulator_finished=False)  # killed before its status said "finished"
    assert not result.safe_to_report
    page = summary_markdown(result, tmp_path / "stick.yaml")
    assert "The simulator reported no counts" in page and "Ticks evaluated by the monitor: 10" in page
    silent_monitor = summary_markdown(LiveResult(**{**checked, "coverage": {}}), tmp_path / "stick.yaml")
    assert "The monitor reported no coverage" in silent_monitor and "Ticks evaluated" not in silent_monitor
    print_summary(result)
    out = capsys.readouterr().out
    assert "NOT CHECKED: the simulator reported no counts" in out and "no pair came within" not in out


def test_the_closest_breach_is_the_deepest_warning_of_each_tick(live):
    # airdrop/closest_breach (for plots): every evaluated tick, the breach with the smallest
    # separation / Eq. 6 distance, or NaN with a count of 0; the same pair the warnings name.
    _, _, mcap, _ = live
    from mcap_ros2.decoder import DecoderFactory

    deepest, closest = [], []
    with mcap.open("rb") as f:
        for _, channel, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/airdrop/interaction_warnings", "/airdrop/closest_breach"]):
            if channel.topic == "/airdrop/closest_breach":
                assert msg.layout.dim[0].label == "separation_m,threshold_m,clearance_m,pairs_breaching"
                closest.append(list(msg.data))
                continue
            pairs = [{v.key: v.value for v in s.values} for s in msg.status
                     if s.name.startswith("airdrop/pair/") and s.level == 1]
            if pairs:
                worst = min(pairs, key=lambda kv: float(kv["separation_m"]) / float(kv["threshold_m"]))
                deepest.append((float(worst["separation_m"]), float(worst["threshold_m"]), len(pairs)))
    breaching = [c for c in closest if c[3] > 0]
    assert deepest and len(breaching) == len(deepest)
    for c, (sep, thr, n) in zip(breaching, deepest, strict=True):
        assert c[0] == pytest.approx(sep, abs=5e-4) and c[1] == pytest.approx(thr, abs=5e-4) and c[3] == n
    assert any(c[3] == 0 and math.isnan(c[0]) for c in closest)  # the ticks nobody was inside Eq. 6
