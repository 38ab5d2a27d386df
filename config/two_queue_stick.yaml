# Paper §4: a two-queue stick from the rear exit, 0.4 s interval, 2.5 m exit width, mixed
# masses (Table 3's 70-145 kg). Several pairs fall below the 13.85 m Eq. 6 safety distance.
/**:
  ros__parameters:
    model: paper            # the inflation constants: paper (Eq. 5 in S, n fitted on V2 alone) or fill_time (Knacke's n·D0/v_s); physics/profiles.py
    aircraft:
      speed: 100.0          # m/s (paper Table 3)
      altitude: 1000.0      # m above the drop zone (paper Table 3)
    drop_zone:
      elevation: 0.0        # m above MSL
    stick:
      masses: [90.0, 120.0, 70.0, 145.0, 90.0, 90.0]   # kg, airborne masses in exit order (Table 3 values)
      queues: 2
      interval: 0.4         # s (paper §4.2)
      exit_width: 2.5       # m (paper §4.2)
      exit_times: []
    parachute:
      nominal_diameter: 11.7
      drag_area: 90.0
      system_length: 8.0
      canopy_length: 5.85
      pilot_drag_area: 0.95
      canopy_mass: 5.7
      pilot_mass: 1.0
      deployment_force: 50.0
    jumper:
      drag_area: 0.5
    physics:
      dt: 0.001
      dt_descent: 0.5
      start_phase: deploying
    publish_rate_hz: 100.0   # Hz
    real_time_factor: 10.0   # 10 × real time at 100 Hz: 0.1 s of sim per tick
