"""The Jazzy node lifecycle every executable shares: init, spin, clean exit 0 on SIGINT/SIGTERM."""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from para_sim_ros.errors import ConfigError

#: Longest wait for work before the loop looks at the stop flag again, s (a Ctrl-C's latency).
POLL = 0.1


class _Stop:
    """SIGINT/SIGTERM set a flag the spin loop checks between callbacks.

    rclpy's own handler shuts the context down at once, under whatever callback is running:
    a 1,000-jumper monitor then died in take_message ("Unable to convert call argument"), and
    every close() that logged ("published ...") printed "Failed to publish log message to
    rosout: publisher's context is invalid". Here the context stays valid until the node has
    finished (its file, its counts), and only then is it shut down.
    """

    requested = False

    def __call__(self, _signum: int, _frame: object) -> None:
        self.requested = True



def spin(factory: Callable[[], Node], name: str, args: list[str] | None = None, *,
         done: Sequence[type[BaseException]] = ()) -> int:
    """Run one node: 0 on Ctrl-C, SIGTERM or a `done` exception; 2 with one log line on a bad parameter.

    The node's close() runs before it is destroyed (log its counts, finish its file).
    """
    node = None
    code = 0
    finished: tuple[type[BaseException], ...] = (KeyboardInterrupt, ExternalShutdownException, *done)
    try:
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except _rclpy.RCLError as exc:  # malformed --ros-args: a trailing -p, `-p :=`, a missing params file
            print(f"[ERROR] [{name}]: bad command line or parameter file: {_first_line(exc)}", file=sys.stderr)
            return 2
        stop = _Stop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, stop)
        node = factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.requested and rclpy.ok():
            executor.spin_once(timeout_sec=POLL)
        drain = getattr(node, "drain", None)  # the recorder takes what DDS has already delivered
        if drain is not None and rclpy.ok():
            drain(executor)
    except ConfigError as exc:
        rclpy.logging.get_logger(name).error(f"bad parameter {exc}")
        code = 2
    except finished:
        pass
    except (_rclpy.RCLError, ParameterException) as exc:
        # Before the node exists: a parameter the middleware refused (a binary file, mixed arrays).
        # After, with the context shut down from outside (not by our signals): a clean exit too.
        if node is None:
            print(f"[ERROR] [{name}]: bad parameter: {_first_line(exc)}", file=sys.stderr)
            code = 2
        elif rclpy.ok():
            raise
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):  # a second signal must not cut the close short
            signal.signal(sig, signal.SIG_IGN)
        if node is not None:
            close = getattr(node, "close", None)  # every node of ours has one; a plain Node needs none
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def _first_line(exc: BaseException) -> str:
    """An exception's message as one short line (rcl's carry a backtrace-like tail)."""
    text = " ".join(str(exc).split("\n")[0].split())
    return text[:300] or type(exc).__name__


def counts_line(verb: str, counts: dict[str, int]) -> str:
    """'published /a=3 /b=5': the per-topic counts a node logs at exit (`para-sim live` reads them)."""
    return f"{verb} " + " ".join(f"{k}={v}" for k, v in sorted(counts.items()))
