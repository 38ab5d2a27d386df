# Paper Table 1, inflation stage: C-9 flat circular canopy from line stretch at 77 m/s (Fig. 4, V2).
# The paper profile's calibration case: its n is fitted here alone (studies/calibration.py, fit_v2)
# and kept for every other case. Experiment: 22.9 m/s at full inflation; the paper's model: 24.7 m/s.
/**:
  ros__parameters:
    model: paper            # the inflation constants: paper (Eq. 5 in S, n fitted on V2 alone) or fill_time (Knacke's n·D0/v_s); physics/profiles.py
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
    jumper:
      drag_area: 0.5        # m², (CA)w: derived from the ≈ 54 m/s belly-to-earth terminal speed of an 80 kg skydiver (0.44 m²) plus equipment
    physics:
      dt: 0.001             # s, RK4 step while deploying (10 × while inflating and settling)
      dt_descent: 0.5       # s, RK4 step in steady descent (the kernel shortens it where a jumper relaxes faster)
      start_phase: inflating  # the test starts at line stretch
    publish_rate_hz: 50.0
    real_time_factor: 1.0
