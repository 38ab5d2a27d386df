# Paper §3.1: the single parachute system of the parametric studies (Table 2 base case).
# One parameter set for every case: the canopy constants below are the ones calibrated
# on the Table 1 C-9 case (config/validation_c9.yaml) and shared by all configs.
/**:
  ros__parameters:
    aircraft:
      speed: 100.0          # m/s, deplaning velocity (paper Table 2)
      altitude: 1000.0      # m above the drop zone (paper Table 2)
    drop_zone:
      elevation: 0.0        # m above MSL
    stick:
      masses: [95.0]        # kg, airborne mass (paper Table 2)
      queues: 1
      interval: 0.4         # s (unused with one system)
      exit_width: 2.5       # m (paper §4.2)
      exit_times: []
    parachute:
      nominal_diameter: 11.7   # m, D0 (paper §3.1)
      drag_area: 90.0          # m², (CA)0 of the main canopy (paper §3.1; the text swaps it with the pilot's)
      system_length: 8.0       # m, L0: "each line is 8.0 m long" (paper §3.1; Eq. 6 uses it as L0)
      canopy_length: 5.85      # m, stretched flat circular canopy = D0/2: the bag pays out 13.85 m in all (S1: stretch at 0.3 s)
      pilot_drag_area: 0.95    # m², (CA)ys (paper §3.1, typo fixed)
      canopy_mass: 5.7         # kg, m_s: estimate, 37 g/m² (1.1 oz/yd²) canopy nylon over pi·D0²/4 = 107.5 m² (4.0 kg) + 30 lines × 8 m × 7 g/m (1.7 kg)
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
      start_phase: deploying
    publish_rate_hz: 50.0
    real_time_factor: 1.0
