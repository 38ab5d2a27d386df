"""Eq. 1-2: snatch force, momentum balance of the two bodies, line-stretch merge."""

import numpy as np
import pytest

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics import canopy, deployment
from para_sim_ros.physics.atmosphere import G0
from para_sim_ros.physics.dynamics import DEPLOYING, ELL
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario

rng = np.random.default_rng(7)


def test_snatch_force_is_never_below_the_bag_strip_force():
    f = deployment.snatch_force_eq2(linear_density=rng.uniform(0, 2, 100), v_rel=rng.normal(0, 30, 100),
                                    deployment_force=np.full(100, 50.0))
    assert np.all(f >= 50.0)


def test_eq1_changes_total_momentum_by_external_forces_only():
    n = 200
    m_s, length, m_w, m_ys = 6.0, 8.0, 88.0, 1.0
    ell = rng.uniform(0, length, n)
    v_rel = rng.uniform(0.1, 60, n)
    v_w = rng.uniform(40, 120, n)
    v_ys = v_w - v_rel
    sin_t = np.sin(rng.uniform(-1.0, 0.2, n))
    q_w, q_ys = rng.uniform(100, 3000, n), rng.uniform(100, 6000, n)
    m_se = canopy.deployed_mass(ell, canopy_mass=m_s, length=length)
    front, back = m_w + m_se, m_ys + m_s - m_se
    lin = canopy.linear_density(ell, canopy_mass=m_s, length=length)
    f_l = deployment.snatch_force_eq2(linear_density=lin, v_rel=v_rel, deployment_force=np.full(n, 50.0))
    a_w, a_b = deployment.deployment_accelerations_eq1(sin_theta=sin_t, q_w=q_w, q_ys=q_ys, f_l=f_l,
                                                       f_ld=np.full(n, 50.0), m_front=front, m_back=back,
                                                       v_rel=v_rel)
    # dP/dt = m_w' a_w + m_b' a_b + (dm/dt)(v_w - v_ys), with dm/dt = m' v_R moved from bag to front.
    dp = front * a_w + back * a_b + lin * v_rel * (v_w - v_ys)
    external = -(front + back) * G0 * sin_t - q_w - q_ys
    assert np.allclose(dp, external, rtol=1e-12, atol=1e-9)
    assert np.allclose(front + back, m_w + m_s + m_ys)


def test_merge_conserves_momentum():
    v = deployment.merge_at_line_stretch(m_front=np.array(95.0), v_w=np.array(90.0), m_back=np.array(1.0),
                                         v_ys=np.array(40.0))
    assert 96.0 * v == pytest.approx(95.0 * 90.0 + 1.0 * 40.0)


def test_mass_is_conserved_and_lines_only_pull_through_a_real_deployment():
    sc = Scenario.load()
    engine = Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    p = engine.p
    seen = []

    def check(e):
        dep = e.phase == DEPLOYING
        if np.any(dep):
            m_se = canopy.deployed_mass(e.state[:, ELL], canopy_mass=p.canopy_mass, length=p.length)
            total = (p.jumper_mass + m_se) + (p.pilot_mass + p.canopy_mass - m_se)
            assert np.allclose(total[dep], p.mass[dep])
            assert np.all(e.snatch_force[dep] >= p.f_ld[dep])
            assert np.all(e.state[:, ELL][dep] <= p.length[dep] + 1e-9)
            seen.append(float(e.state[:, ELL][0]))

    while engine.phase[0] <= DEPLOYING:
        engine.advance_to(engine.t + engine.dt)
        check(engine)
    assert len(seen) > 100 and seen == sorted(seen)  # lines only pay out
    assert engine.summary.peak_snatch_force[0] > 10 * p.f_ld[0]
