"""Generates `messages.py`, the typed message classes, from lida's JSON schemas.

    lida-python-messages --lida lida -o tools/python/lida_component/messages.py

`--lida PATH` asks that lida for every message type's schema (`lida graph --schemas DIR`);
a folder of schema files instead works too (`lida-python-messages DIR`).

Every object type of every schema file (its root and its `$defs`) becomes a dataclass over
`types.Message`; aliases of scalars (`BitSet`, `RunId`) become aliases; a `{stamp, body}`
envelope root is the envelope, not a type of its own. The output depends only on the schemas
(sorted by name), so re-running it on the same schemas gives the same file."""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
from typing import Any

HEADER = '''"""lida's message bodies as Python classes, generated from lida's JSON schemas by
`lida-python-messages --lida lida -o tools/python/lida_component/messages.py`.
Do not edit: re-run the command (a test checks that this file matches the schemas)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

from .types import Message
'''

SCALARS = {"integer": "int", "number": "float", "boolean": "bool", "string": "str"}


def _ref(schema: dict) -> str | None:
    ref = schema.get("$ref", "")
    return ref.rsplit("/", 1)[-1] if ref else None


def kind_of(schema: dict, aliases: dict[str, str]) -> Any:
    """The descriptor (see types.decode) of a property's schema."""
    name = _ref(schema)
    if name:
        return aliases.get(name, name)
    options = schema.get("anyOf") or schema.get("oneOf")
    if options:
        rest = [o for o in options if o.get("type") != "null"]
        if all("const" in o for o in rest) and rest:
            kind: Any = ("enum",) + tuple(o["const"] for o in rest)
        elif len(rest) == 1:
            kind = kind_of(rest[0], aliases)
        else:
            kind = "any"
        return ("optional", kind) if len(rest) < len(options) else kind
    if "enum" in schema:
        return ("enum",) + tuple(schema["enum"])
    types = schema.get("type")
    if isinstance(types, list):
        rest = [t for t in types if t != "null"]
        inner = kind_of({**schema, "type": rest[0]}, aliases) if len(rest) == 1 else "any"
        return ("optional", inner) if "null" in types else inner
    if types == "array":
        return ("list", kind_of(schema.get("items", {}), aliases))
    if types == "object" and "properties" not in schema:
        extra = schema.get("additionalProperties")
        return ("map", kind_of(extra, aliases)) if isinstance(extra, dict) else "any"
    return SCALARS.get(types, "any")


def annotation(kind: Any) -> str:
    if isinstance(kind, tuple):
        if kind[0] == "optional":
            return f"Optional[{annotation(kind[1])}]"
        if kind[0] == "list":
            return f"list[{annotation(kind[1])}]"
        if kind[0] == "map":
            return f"dict[str, {annotation(kind[1])}]"
        return "str"
    return "Any" if kind == "any" else kind


def spec_literal(kind: Any) -> str:
    if isinstance(kind, tuple):
        return "(" + ", ".join(spec_literal(k) if i else repr(k) for i, k in enumerate(kind)) + ",)"
    return repr(kind) if kind in ("int", "float", "bool", "str", "any") else kind


def _doc(text: str | None, indent: str) -> list[str]:
    if not text:
        return []
    lines = text.replace('"""', "'''").splitlines()
    return [f'{indent}"""{lines[0]}'] + [f"{indent}{line}" if line else "" for line in lines[1:]] + [
        f'{indent}"""'
    ] if len(lines) > 1 else [f'{indent}"""{lines[0]}"""']


def collect(schema_dir: pathlib.Path) -> tuple[dict[str, dict], dict[str, tuple[str, str]]]:
    """Object types and scalar aliases of every schema in `schema_dir`, by name."""
    objects: dict[str, dict] = {}
    aliases: dict[str, tuple[str, str]] = {}
    for path in sorted(schema_dir.glob("*.json")):
        schema = json.loads(path.read_text())
        named = dict(schema.get("$defs", {}))
        props = set(schema.get("properties", {}))
        if schema.get("type") == "object" and props and props != {"stamp", "body"}:
            title = schema.get("title") or path.stem.title().replace("_", "")
            named[title] = schema
        for name, definition in named.items():
            if definition.get("type") == "object" and "properties" in definition:
                objects.setdefault(name, definition)
            elif definition.get("type") in SCALARS:
                aliases.setdefault(name, (SCALARS[definition["type"]], definition.get("description", "")))
    return objects, aliases


def render(schema_dir: pathlib.Path) -> str:
    objects, aliases = collect(schema_dir)
    scalar = {name: kind for name, (kind, _) in aliases.items()}
    out = [HEADER]
    for name, (kind, doc) in sorted(aliases.items()):
        out += [f"{name} = {kind}"] + _doc(doc, "") + [""]
    specs = []
    for name, definition in sorted(objects.items()):
        props = definition["properties"]
        required = [p for p in definition.get("required", []) if p in props]
        order = required + [p for p in props if p not in required]
        out += ["", "@dataclass", f"class {name}(Message):"] + _doc(definition.get("description"), "    ")
        for field in order:
            kind = kind_of(props[field], scalar)
            default = "" if field in required else " = None"
            hint = annotation(kind) if field in required else f"Optional[{annotation(kind)}]"
            out += [f"    {field}: {hint}{default}"] + _doc(props[field].get("description"), "    ")
        items = ", ".join(f"{f!r}: {spec_literal(kind_of(props[f], scalar))}" for f in order)
        specs += [f"{name}._spec = {{{items}}}", f"{name}._required = {tuple(required)!r}"]
        out.append("")
    out += ["", "# The field types, set once every class exists (fields may name later classes)."]
    return "\n".join(out + specs) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="lida-python-messages", description=__doc__.splitlines()[0])
    parser.add_argument("schemas", type=pathlib.Path, nargs="?", help="a folder of schema files (*.json)")
    parser.add_argument("--lida", help="the lida command to ask for every type's schema instead")
    parser.add_argument("-o", "--out", type=pathlib.Path, help="the file to write (default: stdout)")
    args = parser.parse_args(argv)
    if (args.schemas is None) == (args.lida is None):
        parser.error("give either a folder of schemas or --lida")
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.schemas
        if args.lida:
            folder = pathlib.Path(tmp)
            done = subprocess.run([args.lida, "graph", "--schemas", str(folder)], capture_output=True, text=True)
            if done.returncode != 0:
                print(f"lida-python-messages: {args.lida} graph --schemas failed: {done.stderr}", file=sys.stderr)
                return 2
        if not folder.is_dir():
            print(f"lida-python-messages: {folder}: not a folder of schema files", file=sys.stderr)
            return 2
        text = render(folder)
    if args.out:
        args.out.write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
