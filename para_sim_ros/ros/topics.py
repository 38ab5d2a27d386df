"""The drop's topic names and QoS profiles: what the simulator offers and the other nodes ask for.

One place for both ends of every topic (the simulator, the monitor, the recorder, `live`):
names relative (`-r __ns:=/team2` moves a whole drop), profiles reliable, with the history a
loaded 2-core machine's Python readers need (DESIGN §5, and README "Where the code differs").
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

#: Reliable, keep last 100: DESIGN §5 says depth 10, but a Python recorder or monitor on a loaded
#: 2-core machine can lag more than 10 ticks at 10× real time, and keep-last then drops samples.
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
#: Samples kept per stick topic, spread over the stick's topics (a writer's history is what a
#: stalled reader can still get: a loaded machine's Python monitor lagged more than 100 ticks
#: and lost ticks). 1,000 per topic (20 s at 50 Hz) for small sticks, never below 100.
HISTORY_BUDGET = 20_000


def stick_qos(n_jumpers: int) -> QoSProfile:
    """Reliable keep-last QoS of the per-jumper topics: HISTORY_BUDGET samples over the jumpers' topics."""
    return QoSProfile(depth=int(min(1000, max(100, HISTORY_BUDGET // max(1, n_jumpers)))),
                      reliability=ReliabilityPolicy.RELIABLE)
#: The stick topics (airdrop/poses, airdrop/twists): one message a tick, keep last 1,000 ticks
#: whatever the stick's size (at 1,000 jumpers a PoseArray is 56 kB: 56 MB of history).
STICK = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The phase topics (airdrop/phases, airdrop/<id>/phase): latched as LATCHED is, for a late joiner,
#: but keeping the last 100 for a reader that fell behind. With a history of one, a reliable writer
#: forgets a message the moment it publishes the next, so one that did not reach a loaded reader in
#: that time is lost: the recorder lost one airdrop/phases message of a 1,000-jumper drop at 50 Hz
#: (bench_live). A late joiner's own depth (1: the monitor) still leaves it the newest.
PHASES_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: /clock: reliable, keep last 1,000 ticks. A use_sim_time node's best-effort reader (rclpy's and
#: rclcpp's ClockQoS) matches a reliable writer; the recorder, which reads as reliably as every
#: writer offers, then keeps every tick's clock (best effort lost 10 of 9,061 at 1,000 jumpers, 50 Hz).
CLOCK_QOS = STICK
#: The per-tick phase events: what the monitor evaluates each tick with and how it knows which
#: ticks exist, so they must survive a stalled reader: reliable, keep last 10,000 (100 s at
#: 100 Hz; keep-all would block the simulator behind a stopped monitor instead). Transient
#: local: a monitor that joins mid-drop still learns every phase so far.
EVENTS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The stick's topics (relative: `-r __ns:=/team2` moves them all). `clock` too: two drops in
#: one graph must not share /clock; a use_sim_time node under a namespace remaps /clock to it.
POSES, TWISTS, PHASES, MARKERS = "airdrop/poses", "airdrop/twists", "airdrop/phases", "airdrop/markers"
EVENTS_TOPIC, SCENARIO, CLOCK, DIAGNOSTICS = "airdrop/events", "airdrop/scenario", "clock", "diagnostics"
#: Each system's trailing length and canopy radius a tick (sensor_msgs/JointState, QoS STICK): with
#: the poses, the parts as the engine has them, so the monitor and `analyze` measure the clearance
#: `jump` does (serialised.deployment_cdr).
DEPLOYMENT = "airdrop/deployment"
#: The monitor's per-pair warnings (DiagnosticArray: WARN per breaching pair, OK when it clears).
WARNINGS = "airdrop/interaction_warnings"
#: The monitor's deepest breach each tick as numbers (std_msgs/Float64MultiArray), for plots.
CLOSEST_BREACH = "airdrop/closest_breach"
#: TF (tf2's conventions: /tf reliable keep last 100, /tf_static reliable transient local keep last 1).
#: Relative like every drop topic: at the root namespace they are /tf and /tf_static; `-r
#: __ns:=/team2` keeps two drops' frames (both have a j01) apart.
TF, TF_STATIC = "tf", "tf_static"
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
TF_STATIC_QOS = LATCHED
#: The frames: the world (FRAME of messages, "map"), the drop-zone target, the release point, the aircraft.
DROP_ZONE_FRAME, RELEASE_FRAME, AIRCRAFT_FRAME = "drop_zone", "release_point", "aircraft"
