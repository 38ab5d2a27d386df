"""`para-sim`, the command line: a package of one module per command family (cli/main.py dispatches)."""

from para_sim_ros.cli.main import build_parser, entry, main
from para_sim_ros.cluster.jump import JUMPER_FIELDS, jump_result  # the CLI's names, as importers have them

__all__ = ["JUMPER_FIELDS", "build_parser", "entry", "jump_result", "main"]
