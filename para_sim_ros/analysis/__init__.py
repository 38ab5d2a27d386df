"""Playback analysis of recordings: trajectories, separations, Eq. 6, warnings vs offline."""
