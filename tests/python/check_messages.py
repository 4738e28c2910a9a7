"""Checks lida_component's generated message classes against the schemas and the messages of a
real recording (read with the independent `mcap` reader).

usage: check_messages.py FILE.mcap

For every JSON channel whose schema lida generated: each class the schema defines has exactly
the schema's properties and required fields; every recorded message decodes with the class of
its port's type and encodes back to the same JSON; and a message with a required field removed
is refused with a DecodeError naming that field. Prints {"checked": {topic: messages}} as JSON.
"""

import json
import sys

from mcap.reader import make_reader

from lida_component import DecodeError, messages
from lida_component.generate import kind_of
from lida_component.types import decode, encode


def resolve(kind):
    """A descriptor with class names replaced by the generated classes."""
    if isinstance(kind, tuple):
        return (kind[0],) + tuple(resolve(k) if i == 0 or kind[0] != "enum" else k for i, k in enumerate(kind[1:]))
    return getattr(messages, kind) if isinstance(kind, str) and hasattr(messages, kind) else kind


def check_classes(schema):
    for name, definition in schema.get("$defs", {}).items():
        if definition.get("type") == "object" and "properties" in definition:
            cls = getattr(messages, name)
            assert set(cls._spec) == set(definition["properties"]), (name, cls._spec)
            assert set(cls._required) == set(definition.get("required", [])), name


def body_kind(schema):
    props = schema.get("properties", {})
    if set(props) == {"stamp", "body"}:
        return resolve(kind_of(props["body"], {})), True
    return resolve(kind_of({"$ref": "#/$defs/" + schema["title"]}, {})), False


def strip_one_required(kind, value):
    """A copy of `value` without one required field of its class, and that field's path."""
    while isinstance(kind, tuple):
        kind = kind[1]
        if isinstance(value, list):
            value = value[0] if value else None
    if not isinstance(kind, type) or not isinstance(value, dict) or not kind._required:
        return None, None
    field = kind._required[-1]
    return {k: v for k, v in value.items() if k != field}, field


def main(path):
    checked, refused = {}, 0
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding != "json" or not schema.name.startswith("lida."):
                continue
            definition = json.loads(schema.data)
            enveloped = set(definition.get("properties", {})) == {"stamp", "body"}
            if not enveloped and not hasattr(messages, definition.get("title", "")):
                continue  # not a message body of the cycle (e.g. a trial's end)
            check_classes(definition)
            kind, enveloped = body_kind(definition)
            value = json.loads(message.data)
            body = value["body"] if enveloped else value
            decoded = decode(kind, body, "body")
            assert encode(decoded) == body, (channel.topic, body)
            broken, field = strip_one_required(kind, body)
            if broken is not None:
                try:
                    decode(kind, broken if not isinstance(body, list) else [broken], "body")
                    raise AssertionError(f"{channel.topic}: a message without `{field}` decoded")
                except DecodeError as e:
                    assert e.field.endswith(field), (e.field, field)
                    refused += 1
            checked[channel.topic] = checked.get(channel.topic, 0) + 1
    print(json.dumps({"checked": checked, "refused": refused}))


if __name__ == "__main__":
    main(sys.argv[1])
