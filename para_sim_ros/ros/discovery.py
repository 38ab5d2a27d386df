"""What the nodes that take every matching topic raw (recorder, viewer) share: topics and their own parameters.

Which topics match the `topics` regexes, which of them are new, their message class, and a
reader QoS every one of their publishers can serve (reliable only if all are, latched only if
all are: a reader asking for more than a writer offers would match nothing).
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable, Container, Iterator, Sequence
from typing import Any

from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription

from para_sim_ros.errors import ConfigError


def own_parameter(node: Node, name: str, default: object) -> object:
    """A node's own declared parameter (not the registry's); a value of the wrong type is a ConfigError naming it."""
    try:
        return node.declare_parameter(name, default).value
    except (InvalidParameterTypeException, InvalidParameterValueException):
        raise ConfigError(name, f"expected {type(default).__name__} like {default!r}") from None


def message_class(type_name: str) -> type:
    """The Python message class of 'pkg/msg/Type'."""
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)  # type: ignore[no-any-return]


def topic_patterns(values: object, namespace: str) -> list[re.Pattern[str]]:
    """The `topics` regexes, each checked (a bad one is a ConfigError naming it); a relative one is in namespace."""
    if not isinstance(values, list | tuple) or not all(isinstance(v, str) for v in values):
        raise ConfigError("topics", "expected a list of regular expressions (strings)")
    out = []
    prefix = namespace.rstrip("/") + "/"
    for k, text in enumerate(values):
        try:
            out.append(re.compile(text if text.startswith("/") else re.escape(prefix) + text))
        except re.error as exc:
            raise ConfigError(f"topics[{k}]", f"{text!r:.60} is not a regular expression ({exc})") from None
    return out


def new_topics(node: Node, patterns: Sequence[re.Pattern[str]], known: Container[str]
               ) -> Iterator[tuple[str, str, list[Any]]]:
    """(topic, type name, publisher infos) of every matching topic not in `known` that has a publisher."""
    for topic, types in node.get_topic_names_and_types():
        if topic in known or not any(p.fullmatch(topic) for p in patterns):
            continue
        infos = node.get_publishers_info_by_topic(topic)
        if infos:
            yield topic, types[0], infos


def latched(infos: Sequence[Any]) -> bool:
    """Every publisher offers transient-local durability (a latched topic: scenario, phases, tf_static)."""
    return all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)


def reader_qos(infos: Sequence[Any], *, depth: int, best_effort: bool = False) -> QoSProfile:
    """A reader QoS every publisher serves; best_effort: never reliable (a reader that must not push back).

    A latched topic stays reliable either way: its one message must arrive for a late joiner.
    """
    keep = latched(infos)
    reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos) and (keep or not best_effort)
    return QoSProfile(depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if keep else DurabilityPolicy.VOLATILE)


def subscribe_raw(node: Node, msg_type: type, topic: str, callback: Callable[[bytes, dict[str, Any]], None],
                  qos: QoSProfile) -> Subscription:
    """A raw subscription (CDR bytes) whose callback also takes the message info (its timestamps).

    rclpy 7.1.6 calls a two-argument callback with the info (Subscription.CallbackType.WithMessageInfo);
    its annotation names only the one-argument form, hence the one ignore, here.
    """
    return node.create_subscription(msg_type, topic, callback, qos, raw=True)  # type: ignore[arg-type]
