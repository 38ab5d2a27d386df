"""`python -m para_sim_ros` runs the `para-sim` command line."""

from para_sim_ros.cli import entry

entry()
