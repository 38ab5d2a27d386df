"""The Jazzy node lifecycle every executable shares: init, spin, clean exit 0 on SIGINT/SIGTERM."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from para_sim_ros.physics.parameters import ConfigError


def spin(factory: Callable[[], Node], name: str, args: list[str] | None = None, *,
         done: Sequence[type[BaseException]] = ()) -> int:
    """Run one node: 0 on Ctrl-C, SIGTERM or a `done` exception; 2 with one log line on a bad parameter.

    The node's close() runs before it is destroyed (log its counts, finish its file).
    """
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        rclpy.spin(node)
    except ConfigError as exc:
        rclpy.logging.get_logger(name).error(f"bad parameter {exc}")
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException, *done):
        pass
    except _rclpy.RCLError:
        # A SIGINT/SIGTERM that shuts the context down while the executor builds its wait
        # set surfaces as "context is not valid": a clean shutdown all the same.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def counts_line(verb: str, counts: dict[str, int]) -> str:
    """'published /a=3 /b=5': the per-topic counts a node logs at exit (`para-sim live` reads them)."""
    return f"{verb} " + " ".join(f"{k}={v}" for k, v in sorted(counts.items()))
