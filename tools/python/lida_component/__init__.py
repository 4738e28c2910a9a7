"""lida components and learning-rate policy servers in Python: one import.

`Component` for a component of the cognitive cycle, `PolicyServer` for a learning-rate policy
served over the bus, `messages` for the typed message bodies (generated from lida's schemas),
`DecodeError` for a message that does not have its type's shape. See docs/components.md."""

from .component import Component
from .policy import Context, PolicyServer
from .types import DecodeError, Message

__all__ = ["Component", "Context", "DecodeError", "Message", "PolicyServer"]
