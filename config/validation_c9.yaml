# Paper Table 1, inflation stage: C-9 flat circular canopy from line stretch at 77 m/s (Fig. 4, V2).
# The calibration case: fill_constant is fitted here (para_sim_ros.studies.calibration) and kept
# for every other case. Experiment: 22.9 m/s at full inflation; the paper's model: 24.7 m/s.
/**:
  ros__parameters:
    aircraft:
      speed: 77.0           # m/s, deployed (line-stretch) velocity (paper Table 1)
      altitude: 1850.0      # m (paper Table 1)
    drop_zone:
      elevation: 0.0        # m above MSL
    stick:
      masses: [204.6]       # kg, M = m_w 200 (paper Table 1 gives the jumper's mass) + canopy 3.6 + pilot/bag 1.0
      queues: 1
      interval: 0.4         # s (unused with one system)
      exit_width: 2.5       # m (paper §4.2)
      exit_times: []
    parachute:
      nominal_diameter: 8.5    # m, D0 (paper Table 1; C-9 28 ft = 8.53 m)
      drag_area: 45.0          # m², (CA)0 (paper Table 1; CD0 0.75-0.80 × 57.2 m² = 43-46 m²)
      system_length: 7.6       # m, L0: not used from line stretch on (estimate, T-10-like lines)
      canopy_length: 4.25      # m, stretched flat circular canopy = D0/2 (not used from line stretch on)
      pilot_drag_area: 0.3     # m², (CA)ys (paper Table 1, deployment column)
      canopy_mass: 3.6         # kg, m_s: estimate, 37 g/m² over 57.2 m² (2.1 kg) + 28 lines × 7.6 m × 7 g/m (1.5 kg)
      pilot_mass: 1.0          # kg, pilot chute + deployment bag: estimate (no source found)
      deployment_force: 50.0   # N, F_LD bag-strip force of Eq. 2: estimate (the paper gives none; < 1 % of F_L)
      fill_constant: 14.85     # -, n of S_m = n·D0 with the time law: full inflation n·D0/v_s after line stretch (Knacke's fill time; n ≈ 8 for solid flat circular at infinite mass, REFERENCES); calibrated on V2, S4, S5 and that anchor (studies/calibration.py, docs/model.md)
      inflation_law: time      # Eq. 5 in v_s·(t - t2): the paper's distance law (inflation_law: distance) fills the 95 kg Section 3 system in 4.4 s, slower than its steady descent (issue 9)
      initial_fill_fraction: 0.461  # -, S1/S_m of Eq. 5: calibrated with n (studies/calibration.py)
      initial_drag_fraction: 0.005  # -, (CA)s(S1)/(CA)0 of Eq. 5: calibrated with n, at the search's lower bound (the linear stage carries almost no drag)
      added_mass_coefficient: 1.0   # -, k_a of m_f = k_a·rho·(2/3)·pi·R_p³: RocketPy's porosity fit gives ≈ 1 at p ≈ 0.04
      projected_diameter_ratio: 0.7 # -, Dp/D0 inflated flat circular (Knacke, unverified)
    jumper:
      drag_area: 0.5        # m², (CA)w: derived from the ≈ 54 m/s belly-to-earth terminal speed of an 80 kg skydiver (0.44 m²) plus equipment
    physics:
      dt: 0.001             # s, RK4 step while deploying (10 × while inflating and settling)
      dt_descent: 0.5       # s, RK4 step in steady descent (the kernel shortens it where a jumper relaxes faster)
      start_phase: inflating  # the test starts at line stretch
    publish_rate_hz: 50.0
    real_time_factor: 1.0
