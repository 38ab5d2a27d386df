# Paper Table 1, deployment stage: line-stretch (deployed) velocity vs deplaning velocity (Fig. 3, V1).
/**:
  ros__parameters:
    model: paper            # the inflation constants: paper (Eq. 5 in S, n fitted on V2 alone) or fill_time (Knacke's n·D0/v_s); physics/profiles.py
    aircraft:
      speed: 80.0           # m/s, deplaning velocity (V1 sweeps 40-120 m/s)
      altitude: 600.0       # m (paper Table 1)
    drop_zone:
      elevation: 0.0        # m above MSL
    stick:
      masses: [108.75]      # kg, M = m_w 102.25 (paper Table 1 gives the jumper's mass) + canopy 5.5 + pilot/bag 1.0
      queues: 1
      interval: 0.4         # s (unused with one system)
      exit_width: 2.5       # m (paper §4.2)
      exit_times: []
    parachute:
      nominal_diameter: 10.6   # m, D0 (paper Table 1)
      drag_area: 48.5          # m², (CA)0: not in Table 1; T-10 scale (D0 10.67 m, (CD·S)0 48-49 m², REFERENCES.md)
      system_length: 10.19     # m, lines: Table 1's "L0 = 15.49 m" read as the deployed length, lines + canopy (D0/2)
      canopy_length: 5.3       # m, stretched flat circular canopy = D0/2 (10.6/2); deployed 15.49 m (Table 1)
      pilot_drag_area: 0.3     # m², (CA)ys (paper Table 1)
      canopy_mass: 5.5         # kg, m_s: estimate, 37 g/m² over 88.2 m² (3.3 kg) + 30 lines × 10 m × 7 g/m (2.1 kg)
      pilot_mass: 1.0          # kg, pilot chute + deployment bag: estimate (no source found)
      deployment_force: 50.0   # N, F_LD bag-strip force of Eq. 2: estimate (the paper gives none; < 1 % of F_L)
    jumper:
      drag_area: 0.5        # m², (CA)w: derived from the ≈ 54 m/s belly-to-earth terminal speed of an 80 kg skydiver (0.44 m²) plus equipment
    physics:
      dt: 0.001             # s, RK4 step while deploying (10 × while inflating and settling)
      dt_descent: 0.5       # s, RK4 step in steady descent (the kernel shortens it where a jumper relaxes faster)
      start_phase: deploying
    publish_rate_hz: 50.0
    real_time_factor: 1.0
