"""Line-first deployment stage, paper Eq. 1-2: jumper W and pilot chute + bag B on one path.

Plain arithmetic on floats or arrays: numpy runs it as it is, ``dynamics`` compiles it with
numba. Call with keywords; the parameters are not keyword-only because numba 0.68 cannot
bind a call to a function whose parameters are all keyword-only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from para_sim_ros.physics.atmosphere import G0

if TYPE_CHECKING:  # the type only: these equations import no numba
    from para_sim_ros.physics.jit import Real


def snatch_force_eq2(linear_density: Real, v_rel: Real,
                     deployment_force: Real) -> Real:
    """Snatch force F_L = m'·v_R² + F_LD, N (Eq. 2).

    m' (kg/m) is the linear density leaving the bag, v_R = v_w - v_ys (m/s) the
    pay-out speed and F_LD (N) the bag-strip force that holds the bag back.
    """
    out: Real = linear_density * v_rel**2 + deployment_force
    return out


def deployment_accelerations_eq1(sin_theta: Real, q_w: Real, q_ys: Real,
                                 f_l: Real, f_ld: Real, m_front: Real,
                                 m_back: Real, v_rel: Real) -> tuple[Real, Real]:
    """dv_w/dt and dv_ys/dt, m/s², of Eq. 1.

    dv_w/dt = -g·sinθ - (Q_w + F_L)/(m_w + m_s,e); dv_ys/dt = -g·sinθ - (Q_ys - F_LD)/(m_ys + m_s,v).
    m_front = m_w + m_s,e and m_back = m_ys + m_s,v (kg). Lines cannot push: while the
    bag is not falling behind (v_R <= 0 and Eq. 1 would close the gap) the two move as
    one body, the static limit of the bag-strip force.
    """
    a_w = -G0 * sin_theta - (q_w + f_l) / m_front
    a_b = -G0 * sin_theta - (q_ys - f_ld) / m_back
    a_one = -G0 * sin_theta - (q_w + q_ys) / (m_front + m_back)
    held = (v_rel <= 0.0) * (a_w <= a_b)  # 1 where held, 0 where free (arithmetic: numpy and numba alike)
    return a_w + held * (a_one - a_w), a_b + held * (a_one - a_b)


def merge_at_line_stretch(m_front: Real, v_w: Real, m_back: Real,
                          v_ys: Real) -> Real:
    """Common speed, m/s, after the inextensible lines snap taut: momentum is conserved."""
    out: Real = (m_front * v_w + m_back * v_ys) / (m_front + m_back)
    return out
