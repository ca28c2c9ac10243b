"""A reader of protobuf messages by their schema, for the tests of the Foxglove view.

The view's channels are protobuf (foxglove-sdk); protobuf itself is not installed. A Foxglove
client gets each channel's schema as a FileDescriptorSet (itself protobuf) and decodes by it;
so does this, with the wire format's four kinds (varint, 64-bit, length-delimited, 32-bit), so a
test reads fields by their names in the schema the server sent, not by numbers written here.
"""

from __future__ import annotations

import struct
from typing import Any

# descriptor.proto's field numbers (google/protobuf/descriptor.proto), the one fixed schema here
_FILE, _FILE_PACKAGE, _FILE_MESSAGES = 1, 2, 4
_MSG_NAME, _MSG_FIELD, _MSG_NESTED = 1, 2, 3
_FIELD_NAME, _FIELD_NUMBER, _FIELD_LABEL, _FIELD_TYPE, _FIELD_TYPE_NAME = 1, 3, 4, 5, 6
_REPEATED, _DOUBLE, _FLOAT, _STRING, _MESSAGE, _BYTES = 3, 1, 2, 9, 11, 12


def _varint(data: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[i]
        value |= (byte & 0x7F) << shift
        i += 1
        if byte < 0x80:
            return value, i
        shift += 7


def wire_fields(data: bytes) -> list[tuple[int, int, Any]]:
    """(field number, wire type, raw value) of each field of one message, in order."""
    fields, i = [], 0
    while i < len(data):
        key, i = _varint(data, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(data, i)
        elif wire == 1:
            value, i = data[i:i + 8], i + 8
        elif wire == 2:
            size, i = _varint(data, i)
            value, i = data[i:i + size], i + size
        elif wire == 5:
            value, i = data[i:i + 4], i + 4
        else:
            raise ValueError(f'wire type {wire} of field {number} not supported')
        fields.append((number, wire, value))
    return fields


def message_types(descriptor_set: bytes) -> dict[str, dict[int, tuple[str, int, int, str]]]:
    """Full message name -> {number: (field name, label, type, type name)} of a FileDescriptorSet."""
    types: dict[str, dict[int, tuple[str, int, int, str]]] = {}

    def add(message: bytes, scope: str) -> None:
        parts = wire_fields(message)
        name = scope + next(v.decode() for n, _, v in parts if n == _MSG_NAME)
        fields = {}
        for number, _, value in parts:
            if number == _MSG_FIELD:
                f = {n: v for n, _, v in wire_fields(value)}
                fields[f[_FIELD_NUMBER]] = (f[_FIELD_NAME].decode(), f.get(_FIELD_LABEL, 1),
                                            f[_FIELD_TYPE], f.get(_FIELD_TYPE_NAME, b'').decode().lstrip('.'))
            elif number == _MSG_NESTED:
                add(value, name + '.')
        types[name] = fields

    for number, _, file in wire_fields(descriptor_set):
        if number != _FILE:
            continue
        parts = wire_fields(file)
        package = next((v.decode() for n, _, v in parts if n == _FILE_PACKAGE), '')
        for n, _, message in parts:
            if n == _FILE_MESSAGES:
                add(message, package + '.' if package else '')
    return types


def decode(data: bytes, name: str, types: dict) -> dict[str, Any]:
    """The message ``name`` in ``data`` as a dict by field name (repeated fields as lists)."""
    out: dict[str, Any] = {}
    for number, _, raw in wire_fields(data):
        if number not in types[name]:
            continue  # a field this schema does not know: skipped, as protobuf does
        field, label, kind, type_name = types[name][number]
        if kind == _DOUBLE:
            value = struct.unpack('<d', raw)[0]
        elif kind == _FLOAT:
            value = struct.unpack('<f', raw)[0]
        elif kind == _STRING:
            value = raw.decode()
        elif kind == _BYTES:
            value = raw
        elif kind == _MESSAGE:
            value = decode(raw, type_name, types)
        else:
            value = raw  # varint kinds: the integer
        if label == _REPEATED:
            out.setdefault(field, []).append(value)
        else:
            out[field] = value
    return out
