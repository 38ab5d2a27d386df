"""Monitor node: pairwise separations of the live stick against Eq. 6, as diagnostics (DESIGN §5)."""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray, PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import String

from para_sim_ros.cluster.pairs import close_pairs, threshold_matrix
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.parameters import ConfigError, Parachute
from para_sim_ros.ros import messages, params
from para_sim_ros.ros.simulator import LATCHED, RELIABLE

POSE_TOPIC = re.compile(r"^/airdrop/([A-Za-z0-9_]+)/pose$")
AIRBORNE = ("deploying", "inflating", "descending")


@dataclass
class Track:
    """The latest of one jumper: pose stamp (s), position (m), phase, exit-order rank."""

    rank: int
    parachute: Parachute
    stamp: float = -np.inf
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    phase: str = "aboard"


class Monitor(Node):
    """Evaluates all pairs whenever a complete set of poses at one stamp has arrived."""

    def __init__(self) -> None:
        super().__init__("monitor")
        self.scenario, self.values = params.load_scenario(self)
        self.add_on_set_parameters_callback(params.runtime_guard(self.values, lambda v: None))
        stick = build_stick(self.scenario)
        self.common = self.scenario.parachute
        self.tracks: dict[str, Track] = {}
        for rank, s in enumerate(stick):
            self._track(s.id, rank, s.parachute)
        # Subscribed so a simulator waiting for its subscribers counts this monitor on every pose topic.
        self.create_subscription(PoseArray, "/airdrop/poses", lambda _m: None, RELIABLE)
        self.warn_pub = self.create_publisher(DiagnosticArray, "/airdrop/interaction_warnings", RELIABLE)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        self.breaching: dict[tuple[str, str], float] = {}
        self.evaluated = -np.inf
        self.published: Counter[str] = Counter()
        self.stats = {"evaluations": 0, "pairs_checked": 0, "warnings": 0, "cleared": 0}
        self.create_timer(0.5, self._discover)
        self.create_timer(1.0 / self.values["diagnostics_rate_hz"], self._health)
        self.get_logger().info(f"monitoring {len(self.tracks)} configured systems (and any discovered)")

    def _track(self, jid: str, rank: int, parachute: Parachute) -> None:
        """Start following a jumper's pose and phase topics."""
        self.tracks[jid] = Track(rank=rank, parachute=parachute)
        self.create_subscription(PoseStamped, f"/airdrop/{jid}/pose", lambda m, j=jid: self._pose(j, m), RELIABLE)
        self.create_subscription(String, f"/airdrop/{jid}/phase", lambda m, j=jid: self._phase(j, m), LATCHED)

    def _discover(self) -> None:
        """Follow jumpers that appear on the graph but are not in the configuration."""
        for name, _types in self.get_topic_names_and_types():
            m = POSE_TOPIC.match(name)
            if m and m.group(1) not in self.tracks:
                rank = len(self.tracks)
                self._track(m.group(1), rank, self.common)
                self.get_logger().info(f"discovered {m.group(1)} (exit rank {rank}, common parachute)")

    def _phase(self, jid: str, msg: String) -> None:
        """Keep the latest phase."""
        self.tracks[jid].phase = msg.data

    def _pose(self, jid: str, msg: PoseStamped) -> None:
        """Keep the latest pose; evaluate once every fresh jumper has reached this stamp."""
        tr = self.tracks[jid]
        tr.stamp = messages.seconds(msg.header.stamp)
        p = msg.pose.position
        tr.position = np.array([p.x, p.y, p.z])
        newest = max(t.stamp for t in self.tracks.values())
        fresh = [t for t in self.tracks.values() if t.stamp >= newest - self.values["stale_after_s"]]
        if tr.stamp > self.evaluated and all(t.stamp == tr.stamp for t in fresh):
            self._evaluate(tr.stamp, fresh)

    def _evaluate(self, t: float, fresh: list[Track]) -> None:
        """All pairs of airborne, fresh jumpers at stamp t: WARN each breach, OK each cleared one."""
        self.evaluated = t
        names = {id(tr): jid for jid, tr in self.tracks.items()}
        active = sorted((tr for tr in fresh if tr.phase in AIRBORNE), key=lambda tr: tr.rank)
        ids = [names[id(tr)] for tr in active]
        statuses = []
        now: dict[tuple[str, str], float] = {}
        if len(active) >= 2:
            pos = np.array([tr.position for tr in active])
            thr = threshold_matrix([tr.parachute for tr in active])
            ii, jj, dd = close_pairs(pos, thr)
            self.stats["pairs_checked"] += len(active) * (len(active) - 1) // 2
            for i, j, d in zip(ii, jj, dd, strict=True):
                lead, follow = active[i], active[j]
                key = (ids[i], ids[j])
                now[key] = float(d)
                statuses.append(messages.status(
                    DiagnosticStatus.WARN, f"airdrop/pair/{key[0]}-{key[1]}",
                    f"{key[0]}-{key[1]} {d:.2f} m apart, below the Eq. 6 distance {thr[i, j]:.2f} m",
                    leader=key[0], follower=key[1], separation_m=float(d), threshold_m=float(thr[i, j]),
                    leader_phase=lead.phase, follower_phase=follow.phase, stamp=t))
        for key in sorted(set(self.breaching) - set(now)):
            a, b = self.tracks[key[0]], self.tracks[key[1]]
            sep = float(np.linalg.norm(a.position - b.position))
            statuses.append(messages.status(
                DiagnosticStatus.OK, f"airdrop/pair/{key[0]}-{key[1]}", f"{key[0]}-{key[1]} clear ({sep:.2f} m)",
                leader=key[0], follower=key[1], separation_m=sep, threshold_m=float("nan"),
                leader_phase=a.phase, follower_phase=b.phase, stamp=t))
            self.stats["cleared"] += 1
        self.stats["evaluations"] += 1
        self.stats["warnings"] += len(now)
        self.breaching = now
        if statuses:
            self.warn_pub.publish(DiagnosticArray(header=messages.header(t), status=statuses))
            self.published["/airdrop/interaction_warnings"] += 1

    def _health(self) -> None:
        """Summary status on /diagnostics."""
        active = sum(1 for tr in self.tracks.values() if tr.phase in AIRBORNE)
        level = DiagnosticStatus.WARN if self.breaching else DiagnosticStatus.OK
        msg = f"{len(self.breaching)} pair(s) below the Eq. 6 distance" if self.breaching else "no pair below Eq. 6"
        t = self.evaluated if np.isfinite(self.evaluated) else 0.0
        st = messages.status(level, "airdrop/monitor", msg, tracked=len(self.tracks), airborne=active,
                             breaching_now=len(self.breaching), last_stamp=t, **self.stats)
        self.diag_pub.publish(DiagnosticArray(header=messages.header(t), status=[st]))
        self.published["/diagnostics"] += 1

    def report(self) -> str:
        """One line with the messages published per topic."""
        return "published " + " ".join(f"{k}={v}" for k, v in sorted(self.published.items()))


def main(args: list[str] | None = None) -> int:
    """Run the monitor until Ctrl-C (exit 0); a bad parameter exits 2 with one log line."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = Monitor()
        rclpy.spin(node)
    except ConfigError as exc:
        rclpy.logging.get_logger("monitor").error(f"bad parameter {exc}")
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.get_logger().info(node.report())
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def entry() -> None:
    """Console script `monitor`."""
    raise SystemExit(main())


if __name__ == "__main__":
    entry()
