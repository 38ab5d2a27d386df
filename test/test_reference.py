"""The compiled engine against the independent DOP853 reference (rtol 1e-10) of the same equations."""

import pytest

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.reference import reference_jump

CASES = {  # both model profiles (physics/profiles.py): the paper's distance law and Knacke's fill time
    "section3_95kg_100ms": ("paper_section3.yaml", {}),
    "c9_table1": ("validation_c9.yaml", {}),
    "145kg_60ms": ("paper_section3.yaml", {"stick.masses": [145.0], "aircraft.speed": 60.0}),
    "section3_fill_time": ("paper_section3.yaml", {"model": "fill_time"}),
    "c9_table1_fill_time": ("validation_c9.yaml", {"model": "fill_time"}),
    "70kg_120ms_fill_time": ("paper_section3.yaml", {"model": "fill_time", "stick.masses": [70.0],
                                                     "aircraft.speed": 120.0}),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_engine_agrees_with_the_dop853_reference(case, config_dir):
    name, overrides = CASES[case]
    sc = Scenario.load(config_dir / name, overrides)
    stick = build_stick(sc)
    engine = Engine(stick, dt=sc.dt, dt_descent=sc.dt_descent)
    engine.run()
    s = engine.summary
    ref = reference_jump(stick[0], start=sc.start_phase)
    assert abs(s.landing_x[0] - ref.landing_x) < 0.1  # m
    assert abs(s.landing_time[0] - ref.landing_time) < 1e-3  # s
    assert abs(s.line_stretch_time[0] - ref.line_stretch_time) < 1e-3  # s
    assert abs(s.full_inflation_time[0] - ref.full_inflation_time) < 1e-3  # s
    assert s.full_inflation_speed[0] == pytest.approx(ref.full_inflation_speed, rel=0.005)
    assert s.peak_opening_force[0] == pytest.approx(ref.peak_opening_force, rel=0.005)
    if sc.start_phase == "deploying":
        assert s.peak_snatch_force[0] == pytest.approx(ref.peak_snatch_force, rel=0.005)
        assert s.line_stretch_speed[0] == pytest.approx(ref.line_stretch_speed, rel=1e-6)
    # What the numbers are today (docs/model.md): far inside the tolerances.
    assert abs(s.landing_x[0] - ref.landing_x) < 1e-3  # m, after 200-280 s of flight
    assert s.peak_opening_force[0] == pytest.approx(ref.peak_opening_force, rel=1e-4)
