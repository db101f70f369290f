"""rosbags' AnyReader, opened one connection at a time: AnyReader.open() parses every connection's message
definition up front and fails the whole recording for one it cannot parse, and rosbag2 stores a service's `.srv`
text (request `---` response) as the definition of its `/…/_service_event` channels. Here a connection whose
definition is a service's or an action's, or does not parse, or does not match its hash, is set aside with the
reason (`skipped`); the others are read as AnyReader reads them. A connection without a definition is set aside
by its type's name alone (`pkg/srv/...`, `pkg/action/...`)."""

from __future__ import annotations

import re
from collections.abc import Callable
from functools import lru_cache

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection, MessageDefinitionFormat
from rosbags.interfaces.typing import Typesdict
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

from .recording import SCHEMA_ERRORS, one_line, ros2_name

_SEPARATOR = re.compile(r"^---\s*$", re.MULTILINE)


def schema_kind(msgtype: str, text: str) -> str | None:
    """"service event schema" or "action schema" where a channel's type or definition is a service's or an
    action's (a `.srv` has one `---` line, a `.action` two), which no message decoder reads; else None."""
    parts = msgtype.split("/")
    separators = len(_SEPARATOR.findall(text))
    if "action" in parts[1:-1] or separators >= 2:
        return "action schema"
    if "srv" in parts[1:-1] or separators == 1:
        return "service event schema"
    return None


class Reader(AnyReader):
    """AnyReader with `skipped`: the connections set aside at open, each with the reason shown to a user."""

    skipped: list[tuple[Connection, str]]

    def _open(self) -> None:
        assert self.stack
        for reader in self.readers:
            self.stack.enter_context(reader)
        connections = [y for x in self.readers for y in x.connections]
        types: Typesdict = {}
        self.skipped, kept = [], []
        described = [c for c in connections if c.msgdef.format != MessageDefinitionFormat.NONE]
        for conn in connections:
            # by its type alone where it has no definition: rosbag2's sqlite3 storage files a service's `.srv`
            # under the service's name (test_msgs/srv/BasicTypes), so its `_Event` channels have none
            if (kind := schema_kind(conn.msgtype, conn.msgdef.data)) is not None:
                self.skipped.append((conn, kind))
                continue
            if conn.msgdef.format == MessageDefinitionFormat.NONE:
                continue
            try:
                types.update(_parse(conn))
            except SCHEMA_ERRORS as exc:  # rosbags' TypesysError, or a definition cut short
                self.skipped.append((conn, f"its definition does not parse ({one_line(exc)})"))
                continue
            kept.append(conn)
        if not described and self.default_typestore is not None:
            types.update(self.default_typestore.fielddefs)
        store = get_typestore(Stores.EMPTY)
        store.register(types)
        hashed = store.hash_rihs01 if self.is2 else lambda name: store.generate_msgdef(name)[1]
        for conn in kept:
            if conn.digest and _digest(hashed, ros2_name(conn.msgtype)) != conn.digest:
                self.skipped.append((conn, "its definition does not match its hash"))
        set_aside = {id(c) for c, _ in self.skipped}
        # those without a definition stay: open_rosbags adds the default typestore's types they lack
        self.connections = [c for c in connections if id(c) not in set_aside]
        self.typestore = store


def _parse(conn: Connection) -> Typesdict:
    """The types one connection's definition holds, as AnyReader parses them."""
    if conn.msgdef.format == MessageDefinitionFormat.MSG:
        return _msg_types(conn.msgdef.data, conn.msgtype)
    sep, types = "=" * 80 + "\n", {}
    if not conn.msgdef.data.startswith(f"{sep}IDL: "):
        return get_types_from_idl(conn.msgdef.data)
    for block in conn.msgdef.data.split(sep)[1:]:
        types.update(get_types_from_idl(block.split("\n", 1)[1]))
    return types


@lru_cache(maxsize=256)
def _msg_types(text: str, msgtype: str) -> Typesdict:
    """A .msg definition's types, parsed once per process (rosbags' parser took half of opening a bag); callers
    only read the result."""
    return get_types_from_msg(text, msgtype)


def _digest(hashed: Callable[[str], object], name: str) -> str | None:
    try:
        return str(hashed(name))
    except SCHEMA_ERRORS:  # a definition that names a type nobody defines
        return None
