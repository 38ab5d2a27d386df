# A nine-ship formation (issue 19): three Vs of three aircraft in trail, 18 jumpers each (162 in
# all), two doors per aircraft. Every formation number is an estimate from REFERENCES.md's
# "Formations" (a unit history quoted by a public article, unverified): 25-100 ft (7.6-30.5 m)
# between aircraft of a V, about 1,000 ft (305 m) from one V to the next, 18 paratroopers an
# aircraft. The formation is rigid in the air mass; each aircraft gives its green light as it
# reaches the lead's release point (physics/formation.py).
/**:
  ros__parameters:
    model: paper
    aircraft:
      speed: 67.0           # m/s: 130 kn, the C-17 personnel-drop speed (US Army FM/TC 3-21.220, REFERENCES.md)
      altitude: 381.0       # m above the drop zone: 1,250 ft, a drop altitude a CARP example uses (REFERENCES.md)
      heading: 90.0         # deg true
    drop_zone:
      elevation: 0.0
    stick:
      masses: [110.0, 110.0, 110.0, 110.0, 110.0, 110.0, 110.0, 110.0, 110.0,
               110.0, 110.0, 110.0, 110.0, 110.0, 110.0, 110.0, 110.0, 110.0]   # kg, each aircraft's 18 (estimate: jumper, equipment, parachutes)
      queues: 2             # both side doors, alternating
      interval: 0.5         # s between exits of the stick: 1 s per door, two doors (FM/TC 3-21.220, REFERENCES.md)
      exit_width: 4.0       # m between the two doors (estimate: a C-130's fuselage is about 4.3 m wide)
    formation:
      pattern:
        elements: 3         # three Vs in trail
        ships: 3            # a V of three: the element lead, a right and a left wingman
        in_trail: 305.0     # m between V leads (about 1,000 ft; estimate)
        lateral: 30.0       # m across between neighbours of a V (about 100 ft; estimate)
        stagger: 30.0       # m each wingman behind its lead (estimate)
        step_up: 30.0       # m each V above the one ahead (estimate: elements are stepped up)
    dispersion:              # read by montecarlo and plan --dispersion only (the nodes ignore it)
      exit_time: {dist: normal, sigma: 0.05}      # s per jumper (as config/montecarlo_stick.yaml: estimate)
      mass: {dist: normal, sigma: 3.0}            # kg (estimate)
      release:                                    # per aircraft: station-keeping and green-light errors (estimates)
        along: {dist: normal, sigma: 15.0}        # m along the track (half a ship spacing at 2 sigma)
        across: {dist: normal, sigma: 5.0}        # m across it
        time: {dist: normal, sigma: 0.2}          # s added to its green light
    physics:
      dt: 0.001
      dt_descent: 0.5
      start_phase: deploying
    publish_rate_hz: 10.0    # Hz
    real_time_factor: 1.0
