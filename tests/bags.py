"""Bags read back through rosbags' own AnyReader: the reference the project's readers are held to."""

from __future__ import annotations

import pathlib

from rosbags.highlevel import AnyReader

from furuta_bench.bags import bagio


def anyreader_payloads(path: pathlib.Path) -> dict[str, list[tuple[int, bytes]]]:
    """(log time, payload) per topic, in the order rosbags gives them."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    with AnyReader([path], default_typestore=bagio.typestore()) as reader:
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, bytes(raw)))
    return out
