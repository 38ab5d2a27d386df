"""`para-sim live` with paths rcl would reinterpret: everything lands where it was asked, nothing beside it.

rcl reads a node's `-p name:=value` as YAML, where ` #` starts a comment: `--out "DIR/run #1"` once
put the bag in `DIR/run/` and a config named `drop #2.yaml` recorded to `out/drop` (issue 33 item 2).
"""

from conftest import run_cli, write_params


def test_an_out_and_a_config_with_a_hash_in_their_names_keep_every_file_inside(tmp_path):
    where = tmp_path / "cfg"
    where.mkdir()
    cfg = write_params(where / "drop #2.yaml", **{"aircraft.speed": 100.0, "aircraft.altitude": 120.0,
                                                  "stick.masses": [90.0, 120.0], "stick.queues": 1,
                                                  "publish_rate_hz": 50.0, "real_time_factor": 4.0})
    out = tmp_path / "run #1"
    r = run_cli("live", "--config", str(cfg), "--out", str(out))
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert (out / "drop #2" / "metadata.yaml").is_file() and (out / "drop #2" / "drop #2_0.mcap").is_file()
    assert (out / "summary.md").is_file() and (out / "logs" / "monitor.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg", "run #1"]  # no "run" beside it
    assert sorted(p.name for p in out.iterdir()) == ["drop #2", "logs", "summary.md"]
    assert "every published message recorded" in r.stdout
