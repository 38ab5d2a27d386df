"""Sticks of parachute systems: exit schedules, pairwise separations and Eq. 6 safety."""
