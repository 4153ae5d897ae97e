"""The protobuf messages of an Apollo HD map (``apollo.hdmap.Map``), declared in Python.

Only the fields a lane-graph reader needs are declared (field numbers from Apollo's ``map*.proto``, listed in
``shared/specs/apollo_hdmap.md``); protobuf skips every other field. No ``protoc`` is needed: the descriptor is
built as a ``FileDescriptorProto`` and the classes come from ``message_factory.GetMessageClass``.
"""

from __future__ import annotations

from functools import lru_cache

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

_F = descriptor_pb2.FieldDescriptorProto
OPTIONAL, REPEATED = _F.LABEL_OPTIONAL, _F.LABEL_REPEATED
DOUBLE, STRING, BYTES, ENUM, MESSAGE = _F.TYPE_DOUBLE, _F.TYPE_STRING, _F.TYPE_BYTES, _F.TYPE_ENUM, _F.TYPE_MESSAGE
PACKAGE = "smart_apollo.hdmap"  # our own package name, so it never clashes with a real Apollo descriptor

# message → [(name, number, label, type, message or enum type name)]
MESSAGES: dict[str, list[tuple[str, int, int, int, str | None]]] = {
    "Id": [("id", 1, OPTIONAL, STRING, None)],
    "PointENU": [("x", 1, OPTIONAL, DOUBLE, None), ("y", 2, OPTIONAL, DOUBLE, None), ("z", 3, OPTIONAL, DOUBLE, None)],
    "LineSegment": [("point", 1, REPEATED, MESSAGE, "PointENU")],
    "CurveSegment": [
        ("line_segment", 1, OPTIONAL, MESSAGE, "LineSegment"),
        ("s", 6, OPTIONAL, DOUBLE, None),
        ("start_position", 7, OPTIONAL, MESSAGE, "PointENU"),
        ("heading", 8, OPTIONAL, DOUBLE, None),
        ("length", 9, OPTIONAL, DOUBLE, None),
    ],
    "Curve": [("segment", 1, REPEATED, MESSAGE, "CurveSegment")],
    "LaneBoundary": [("curve", 1, OPTIONAL, MESSAGE, "Curve")],
    "Lane": [
        ("id", 1, OPTIONAL, MESSAGE, "Id"),
        ("central_curve", 2, OPTIONAL, MESSAGE, "Curve"),
        ("left_boundary", 3, OPTIONAL, MESSAGE, "LaneBoundary"),
        ("right_boundary", 4, OPTIONAL, MESSAGE, "LaneBoundary"),
        ("length", 5, OPTIONAL, DOUBLE, None),
        ("speed_limit", 6, OPTIONAL, DOUBLE, None),
        ("predecessor_id", 8, REPEATED, MESSAGE, "Id"),
        ("successor_id", 9, REPEATED, MESSAGE, "Id"),
        ("left_neighbor_forward_lane_id", 10, REPEATED, MESSAGE, "Id"),
        ("right_neighbor_forward_lane_id", 11, REPEATED, MESSAGE, "Id"),
        ("type", 12, OPTIONAL, ENUM, "LaneType"),
        ("turn", 13, OPTIONAL, ENUM, "LaneTurn"),
        ("junction_id", 16, OPTIONAL, MESSAGE, "Id"),
    ],
    "Projection": [("proj", 1, OPTIONAL, STRING, None)],
    "Header": [
        ("version", 1, OPTIONAL, BYTES, None),
        ("date", 2, OPTIONAL, BYTES, None),
        ("projection", 3, OPTIONAL, MESSAGE, "Projection"),
        ("vendor", 12, OPTIONAL, BYTES, None),
    ],
    "Map": [("header", 1, OPTIONAL, MESSAGE, "Header"), ("lane", 4, REPEATED, MESSAGE, "Lane")],
}
ENUMS = {
    "LaneType": [("NONE", 1), ("CITY_DRIVING", 2), ("BIKING", 3), ("SIDEWALK", 4), ("PARKING", 5), ("SHOULDER", 6)],
    "LaneTurn": [("NO_TURN", 1), ("LEFT_TURN", 2), ("RIGHT_TURN", 3), ("U_TURN", 4)],
}


def _file_descriptor() -> descriptor_pb2.FileDescriptorProto:
    fd = descriptor_pb2.FileDescriptorProto(name="smart_apollo_hdmap.proto", package=PACKAGE, syntax="proto2")
    for name, values in ENUMS.items():
        e = fd.enum_type.add(name=name)
        for vname, number in values:
            e.value.add(name=f"{name.upper()}_{vname}", number=number)
    for name, fields in MESSAGES.items():
        m = fd.message_type.add(name=name)
        for fname, number, label, ftype, type_name in fields:
            f = m.field.add(name=fname, number=number, label=label, type=ftype)
            if type_name:
                f.type_name = f".{PACKAGE}.{type_name}"
    return fd


@lru_cache(maxsize=None)
def message_classes() -> dict[str, type]:
    """``{"Map": MapClass, "Lane": …}``, built once per process in a private descriptor pool."""
    pool = descriptor_pool.DescriptorPool()
    pool.Add(_file_descriptor())
    return {name: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{PACKAGE}.{name}")) for name in MESSAGES}


def lane_type_name(value: int) -> str:
    return dict((v, n) for n, v in ENUMS["LaneType"]).get(value, "UNKNOWN")
