"""Parameter text read safely: the YAML rcl accepts, bounded in size and depth, and one error type.

A config is user input: it is read as rcl reads it (`1e-3` is a number), without aliases, at
most MAX_YAML_DEPTH levels and MAX_CONFIG_BYTES bytes, from regular UTF-8 files only, and every
problem is one ConfigError (para_sim_ros.errors) naming the field.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from para_sim_ros.errors import ConfigError

#: Largest parameter file read, bytes (a stick of MAX_SYSTEMS masses and a sounding fit easily).
MAX_CONFIG_BYTES = 1 << 20
#: Deepest YAML nesting accepted (a parameter file nests a handful of levels).
MAX_YAML_DEPTH = 64


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader with rcl's reading of plain scalars, no aliases and bounded nesting.

    rcl (the nodes' parser) reads `1e-3` as a double where YAML 1.1 sees a string; aliases
    are refused (an alias bomb expands exponentially, and rcl does not take them either).
    """

    depth = 0

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark  # type: ignore[no-untyped-call]  # PyYAML's stubs leave it bare
            raise yaml.YAMLError(f"YAML aliases (*name) are not accepted (line {mark.line + 1})")
        self.depth += 1
        if self.depth > MAX_YAML_DEPTH:
            raise yaml.YAMLError(f"nested deeper than {MAX_YAML_DEPTH} levels")
        try:
            node = super().compose_node(parent, index)  # type: ignore[arg-type]  # PyYAML's stubs: parent is a Node
            if node is None:  # a document PyYAML composes to nothing (the stubs allow it)
                raise yaml.YAMLError("an empty YAML node")
            return node
        finally:
            self.depth -= 1


#: rcl's plain-scalar double: `1e-3`, `5E+2` (YAML 1.1 wants a dot).
_RCL_FLOAT = __import__("re").compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$")
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _RCL_FLOAT, list("-+0123456789."))

#: libyaml's safe loader where PyYAML has it (its wheels do): a 1,000-jumper stick's file in 6 ms, not 45.
LIBYAML: bool = bool(getattr(yaml, "__with_libyaml__", False))


class _CLoader(yaml.CSafeLoader if LIBYAML else yaml.SafeLoader):  # type: ignore[misc]  # either base is a loader
    """libyaml's safe loader with rcl's plain-scalar double (as _Loader); aliases and depth screened first."""


_CLoader.add_implicit_resolver("tag:yaml.org,2002:float", _RCL_FLOAT, list("-+0123456789."))

#: Plain scalars YAML 1.1 reads as numbers and rcl as strings: with an underscore (`1_000`) or a
#: sexagesimal colon (`1:30`). Read as rcl reads them (strings, which a number parameter refuses),
#: the CLI and the nodes cannot differ on them: `live` started every node and then exited 1.
_NOT_RCL_NUMBER = __import__("re").compile(r"^(?=[^#]*[_:])[-+]?[0-9][0-9_:]*(?:\.[0-9_]*)?(?:[eE][-+]?[0-9_]+)?$")
for _loader in (_Loader, _CLoader):
    for _first in "-+0123456789":
        _loader.yaml_implicit_resolvers.setdefault(_first, []).insert(0, ("tag:yaml.org,2002:str", _NOT_RCL_NUMBER))


def _screen(text: str) -> None:
    """Refuse aliases and nesting past MAX_YAML_DEPTH from libyaml's events, before anything is composed.

    _Loader's rules, counted as it counts (every node one level: a scalar in a mapping is one
    deeper than the mapping).
    """
    depth = 0
    # per open collection: a mapping's keys so far and whether its next node is a key (None: a sequence)
    frames: list[tuple[set[str], list[bool]] | None] = []
    for ev in yaml.parse(text, Loader=yaml.CSafeLoader if LIBYAML else yaml.SafeLoader):
        node = isinstance(ev, yaml.ScalarEvent | yaml.AliasEvent | yaml.CollectionStartEvent)
        if node and frames and frames[-1] is not None:
            seen, want_key = frames[-1]
            if want_key[0] and isinstance(ev, yaml.ScalarEvent):
                if ev.value in seen:  # PyYAML keeps the last, rcl merges both: refused, as the nodes must agree
                    line = f" (line {ev.start_mark.line + 1})" if ev.start_mark is not None else ""
                    raise yaml.YAMLError(f"{_key_label(ev.value)} appears twice in one mapping{line}: rcl "
                                         "merges such blocks where this reader would keep the last; give it once")
                seen.add(ev.value)
            want_key[0] = not want_key[0]  # a collection as a value: the parent's next node, after it, is a key
        if isinstance(ev, yaml.AliasEvent):
            line = f" (line {ev.start_mark.line + 1})" if ev.start_mark is not None else ""
            raise yaml.YAMLError(f"YAML aliases (*name) are not accepted{line}")
        if isinstance(ev, yaml.CollectionStartEvent | yaml.ScalarEvent) and depth + 1 > MAX_YAML_DEPTH:
            raise yaml.YAMLError(f"nested deeper than {MAX_YAML_DEPTH} levels")
        if isinstance(ev, yaml.CollectionStartEvent):
            depth += 1
            frames.append((set(), [True]) if isinstance(ev, yaml.MappingStartEvent) else None)
        elif isinstance(ev, yaml.CollectionEndEvent):
            depth -= 1
            frames.pop()


def _key_label(key: str) -> str:
    """How an error names a mapping key: quoted if it reads as a parameter name, else not (no foreign file's text)."""
    import re

    return f"key {key!r}" if re.fullmatch(r"[/*~A-Za-z0-9_.]{1,100}", key) else "a key"


def parse_yaml(text: str, *, field: str) -> Any:
    """A YAML document read as the nodes read it (see _Loader); raises ConfigError naming `field`."""
    try:
        _screen(text)
        if not LIBYAML:
            return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
        return yaml.load(text, Loader=_CLoader)  # noqa: S506 - a CSafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        what = getattr(exc, "problem", None) or str(exc)
        if "maximum nesting depth" in what:  # libyaml's own limit (1,000 levels), met while scanning ahead
            what = f"nested deeper than {MAX_YAML_DEPTH} levels"
        raise ConfigError(field, f"not valid YAML{where}: {what}") from None
    except (ValueError, RecursionError) as exc:  # a 5,000-digit integer; pathological nesting
        raise ConfigError(field, f"not a readable YAML value ({type(exc).__name__}: {exc})") from None


def read_config_text(path: str | Path, *, field: str, limit: int = MAX_CONFIG_BYTES) -> str:
    """A regular UTF-8 file of at most `limit` bytes, read whole; raises ConfigError naming `field`."""
    p = Path(path)
    try:
        if not p.is_file():
            raise ConfigError(field, f"{path} is not a regular file" if p.exists() else f"{path}: no such file")
        if p.stat().st_size > limit:
            raise ConfigError(field, f"{path} is larger than {limit} bytes: not a parameter file")
        with p.open("rb") as f:
            raw = f.read(limit + 1)
        return raw.decode("utf-8")
    except OSError as exc:
        raise ConfigError(field, f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(field, f"{path} is not UTF-8 text") from None
