"""Checks a recording's Foxglove channels against Foxglove's own SDK (PyPI `foxglove-sdk`).

A channel whose schema is `foxglove.<Name>` must be protobuf with the SDK's own schema (the
FileDescriptorSet of `foxglove.messages.<Name>.get_schema()`). Each of its messages is decoded
with Google's `protobuf` package from the schema the recording holds (not from lida's code),
rebuilt field by field as the SDK's `foxglove.messages.<Name>` and encoded again with it: the
bytes must be the recorded ones. A field the SDK does not know, a field the message lacks, a
wrong type or an enum value out of range fails the check, naming the channel, the message and
the field path.

Usage: check_foxglove.py FILE.mcap   -> prints {"checked": {schema: count}} as JSON, exit 0;
                                        on the first mismatch prints it on stderr, exit 1.
"""

import inspect
import json
import sys

import foxglove.messages as fm
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.descriptor import FieldDescriptor
from mcap.reader import make_reader

# Which SDK type a nested field holds ("[T]": a list of T). Leaves (numbers, strings, bools)
# are passed as they are and checked by the SDK's constructors.
NESTED = {
    "SceneUpdate": {"entities": "[SceneEntity]", "deletions": "[SceneEntityDeletion]"},
    "SceneEntity": {
        "timestamp": "Timestamp",
        "lifetime": "Duration",
        "metadata": "[KeyValuePair]",
        "arrows": "[ArrowPrimitive]",
        "cubes": "[CubePrimitive]",
        "spheres": "[SpherePrimitive]",
        "cylinders": "[CylinderPrimitive]",
        "lines": "[LinePrimitive]",
        "triangles": "[TriangleListPrimitive]",
        "texts": "[TextPrimitive]",
        "models": "[ModelPrimitive]",
    },
    "CubePrimitive": {"pose": "Pose", "size": "Vector3", "color": "Color"},
    "CylinderPrimitive": {"pose": "Pose", "size": "Vector3", "color": "Color"},
    "LinePrimitive": {
        "type": "LinePrimitiveLineType",
        "pose": "Pose",
        "points": "[Point3]",
        "color": "Color",
        "colors": "[Color]",
    },
    "Pose": {"position": "Vector3", "orientation": "Quaternion"},
    "FrameTransform": {"timestamp": "Timestamp", "translation": "Vector3", "rotation": "Quaternion"},
}

# Foxglove's LineType enum, by its JSON (integer) value.
LINE_TYPES = {0: "LineStrip", 1: "LineLoop", 2: "LineList"}


class Mismatch(Exception):
    pass


def build(type_name, value, path):
    if type_name.startswith("["):
        if not isinstance(value, list):
            raise Mismatch(f"{path}: expected a list of {type_name[1:-1]}, got {value!r:.80}")
        return [build(type_name[1:-1], v, f"{path}[{i}]") for i, v in enumerate(value)]
    if type_name == "LinePrimitiveLineType":
        if value not in LINE_TYPES:
            raise Mismatch(f"{path}: line type {value!r} is not one of {sorted(LINE_TYPES)}")
        return getattr(fm.LinePrimitiveLineType, LINE_TYPES[value])
    if type_name in ("Timestamp", "Duration"):
        cls = getattr(fm, type_name)
        if not isinstance(value, dict) or set(value) != {"sec", "nsec"}:
            raise Mismatch(f"{path}: a {type_name} is {{sec, nsec}}, got {value!r:.80}")
        return cls(sec=value["sec"], nsec=value["nsec"])
    cls = getattr(fm, type_name, None)
    if cls is None:
        raise Mismatch(f"{path}: the SDK has no type {type_name}")
    if not isinstance(value, dict):
        raise Mismatch(f"{path}: expected a {type_name} object, got {value!r:.80}")
    fields = set(inspect.signature(cls).parameters)
    unknown, missing = set(value) - fields, fields - set(value)
    if unknown:
        raise Mismatch(f"{path}: {type_name} has no field(s) {sorted(unknown)}")
    if missing:
        raise Mismatch(f"{path}: {type_name} field(s) {sorted(missing)} missing")
    nested = NESTED.get(type_name, {})
    kwargs = {}
    for key, v in value.items():
        kwargs[key] = build(nested[key], v, f"{path}.{key}") if key in nested else v
    try:
        return cls(**kwargs)
    except (TypeError, ValueError, OverflowError) as e:
        raise Mismatch(f"{path}: the SDK refuses this {type_name}: {e}") from e


def decoder(schema):
    """The protobuf class of `schema` (a FileDescriptorSet), built by Google's protobuf."""
    files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def as_dict(message):
    """A decoded protobuf message as the SDK's constructors take it: every field, time as
    {sec, nsec}, enums as their numbers."""
    name = message.DESCRIPTOR.full_name
    if name in ("google.protobuf.Timestamp", "google.protobuf.Duration"):
        return {"sec": message.seconds, "nsec": message.nanos}
    out = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        is_message = field.type == FieldDescriptor.TYPE_MESSAGE
        if field.is_repeated:
            out[field.name] = [as_dict(v) if is_message else v for v in value]
        elif is_message:
            if not message.HasField(field.name):
                raise Mismatch(f"{name}.{field.name} is not set")
            out[field.name] = as_dict(value)
        else:
            out[field.name] = value
    return out


def main():
    checked = {}
    decoders = {}
    with open(sys.argv[1], "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if schema is None or not schema.name.startswith("foxglove."):
                continue
            name = schema.name[len("foxglove."):]
            if channel.message_encoding != "protobuf" or schema.encoding != "protobuf":
                raise SystemExit(
                    f"{channel.topic}: encoding {channel.message_encoding} with a "
                    f"{schema.encoding} schema, not protobuf")
            sdk = getattr(fm, name)
            theirs = sdk.get_schema()
            if theirs.name != schema.name or bytes(theirs.data) != bytes(schema.data):
                raise SystemExit(f"{channel.topic}: schema {schema.name} is not the SDK's")
            where = f"{channel.topic} #{message.sequence}"
            if schema.id not in decoders:
                decoders[schema.id] = decoder(schema)
            try:
                decoded = decoders[schema.id].FromString(message.data)
                built = build(name, as_dict(decoded), where)
            except Mismatch as e:
                print(f"{where}: {e}", file=sys.stderr)
                sys.exit(1)
            if bytes(built.encode()) != bytes(message.data):
                print(f"{where}: the SDK encodes the decoded message differently", file=sys.stderr)
                sys.exit(1)
            checked[schema.name] = checked.get(schema.name, 0) + 1
    print(json.dumps({"checked": checked}))


if __name__ == "__main__":
    main()
